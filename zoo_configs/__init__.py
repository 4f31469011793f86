"""The pipeline's hyperparameter files, ``<algo>.yml``, installed as the package ``sb3_mqf.zoo_configs``."""
