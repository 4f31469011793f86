"""The experiment pipeline behind the ``sb3-mqf`` command (rl-baselines3-zoo's workflow).

:mod:`~sb3_mqf.zoo.cli` parses the command line and calls ``train``
(:mod:`~sb3_mqf.zoo.train`, one :mod:`~sb3_mqf.zoo.job` per run), ``evaluate``,
``plot`` or ``report``; below them, :mod:`~sb3_mqf.zoo.build` turns a YAML
entry (:mod:`~sb3_mqf.zoo.hyperparams`) into envs (:mod:`~sb3_mqf.zoo.env_ids`
says which ids ``--env`` takes) and a model,
:class:`~sb3_mqf.zoo.run_folder.RunFolder` owns a run folder's files and state
(config, status, checkpoints and the one to resume from, the replay buffer file,
the lock of :mod:`~sb3_mqf.zoo.locks`, evaluations), and
:mod:`~sb3_mqf.zoo.runs` finds runs and tells the finished ones.
"""
