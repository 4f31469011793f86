"""The experiment pipeline behind the ``sb3-mqf`` command (rl-baselines3-zoo's workflow).

:mod:`~sb3_mqf.zoo.cli` parses the command line and calls ``train``
(:mod:`~sb3_mqf.zoo.train`), ``evaluate``, ``plot`` or ``report``; below them,
:mod:`~sb3_mqf.zoo.build` turns a YAML entry (:mod:`~sb3_mqf.zoo.hyperparams`)
into envs and a model, and :mod:`~sb3_mqf.zoo.run_folder` reads and writes run
folders.
"""
