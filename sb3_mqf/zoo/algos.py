"""The ``ALGOS`` registry: algorithm name (as on the command line and in ``zoo_configs/``) -> class.

As in rl-baselines3-zoo, the algorithm name picks both the class and the YAML
file ``zoo_configs/<name>.yml``, and names the run folders ``logs/<name>/``.
The paper's variants that differ only by one constructor argument get their
own names and files, so that each cell of the paper's tables is one
``--algo``: ``mqf`` (VDN mixer) and ``mqf_qmix`` (``mixer: qmix``),
``maddpg`` (MADDPG-Ind, ``reward: individual``) and ``maddpg_team``
(``reward: team``); ``mqf_authors`` and ``iqf_authors`` are presets that run as the
authors' code did (``zoo_configs/mqf_authors.yml`` cites each setting). A variant whose
file would repeat another's but for one key reads that file (:attr:`AlgoSpec.config`)
with the key set here (:attr:`AlgoSpec.variant`): ``maddpg_team`` is ``maddpg.yml`` with
``reward: team``, ``matd3_team`` ``matd3.yml`` likewise. Either way the saved
``config.yml`` of a run records every key that ran.

Classes are named by their import path and imported on first use, so an
algorithm the installed package lacks is one line of error
(:meth:`AlgoSpec.load_class`), not a failed import of the registry.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from sb3_mqf.zoo.errors import ZooError, did_you_mean

__all__ = ["ALGOS", "AlgoSpec", "get_algo", "method_label"]


@dataclass(frozen=True)
class AlgoSpec:
    """One registered algorithm.

    :param name: command-line name, YAML file stem and log folder name
    :param class_path: ``"module:Class"`` of the SB3 algorithm class
    :param label: the method's name in the paper's tables and in plots
    :param description: one line for ``sb3-mqf train --help`` and error messages
    :param beyond_paper: a method the paper does not compare (``report`` says so under its tables)
    :param config: stem of the YAML file in ``zoo_configs/`` (default: ``name``)
    :param variant: ``(key, value)`` pairs set over every entry of that file
    """

    name: str
    class_path: str
    label: str
    description: str
    beyond_paper: bool = False
    config: str = ""
    variant: tuple[tuple[str, Any], ...] = ()

    @property
    def config_stem(self) -> str:
        """The YAML file this algorithm reads, ``zoo_configs/<config_stem>.yml``."""
        return self.config or self.name

    def load_class(self) -> type:
        """Import and return the algorithm class.

        :raises ZooError: when the class cannot be imported (for example an
            algorithm of this registry that the installed package lacks)
        """
        module_name, class_name = self.class_path.split(":")
        try:
            return getattr(importlib.import_module(module_name), class_name)
        except (ImportError, AttributeError) as exc:
            raise ZooError(f"algorithm {self.name!r} ({self.class_path}) is not available: {exc}") from None

    def layout(self) -> str:
        """``"agents"``, ``"central"`` or ``"single"`` (single-agent, e.g. QF): the class's ``layout``."""
        return str(getattr(self.load_class(), "layout", "single"))


#: name -> spec, in the order of the paper's tables (QF first: the single-agent base).
ALGOS: dict[str, AlgoSpec] = {
    spec.name: spec
    for spec in (
        AlgoSpec("qf", "sb3_mqf:QF", "QF", "single-agent Q-functionals"),
        AlgoSpec("cqf", "sb3_mqf:CQF", "CQF", "centralised Q-functional over the joint action"),
        AlgoSpec("cddpg", "sb3_mqf:CDDPG", "CDDPG", "centralised DDPG over the joint action"),
        AlgoSpec("iqf", "sb3_mqf:IQF", "IQF", "independent Q-functionals, one per agent"),
        AlgoSpec("iddpg", "sb3_mqf:IDDPG", "IDDPG", "independent DDPG, one per agent"),
        AlgoSpec("mqf", "sb3_mqf:MQF", "MQF", "mixed Q-functionals, VDN mixer"),
        AlgoSpec("mqf_qmix", "sb3_mqf:MQF", "MQF-QMIX", "mixed Q-functionals, QMIX mixer"),
        AlgoSpec("iqf_authors", "sb3_mqf:IQF", "IQF-authors", "IQF with the authors' code's settings"),
        AlgoSpec("mqf_authors", "sb3_mqf:MQF", "MQF-authors", "MQF with the authors' code's settings"),
        AlgoSpec("mqf_qmix_pymarl", "sb3_mqf:MQF", "MQF-QMIX-pymarl", "MQF-QMIX with pymarl's recipe"),
        AlgoSpec("maddpg", "sb3_mqf:MADDPG", "MADDPG-Ind", "MADDPG trained on individual rewards"),
        AlgoSpec(
            "maddpg_team",
            "sb3_mqf:MADDPG",
            "MADDPG-Team",
            "MADDPG trained on the team reward",
            config="maddpg",
            variant=(("reward", "team"),),
        ),
        AlgoSpec("matd3", "sb3_mqf:MATD3", "MATD3-Ind", "MATD3 on individual rewards", beyond_paper=True),
        AlgoSpec(
            "matd3_team",
            "sb3_mqf:MATD3",
            "MATD3-Team",
            "MATD3 on the team reward",
            beyond_paper=True,
            config="matd3",
            variant=(("reward", "team"),),
        ),
        AlgoSpec("facmac", "sb3_mqf:FACMAC", "FACMAC", "per-agent critics mixed by QMIX", beyond_paper=True),
    )
}


def get_algo(name: str) -> AlgoSpec:
    """The spec of ``name``.

    :raises ZooError: unknown name; the message lists the valid ones
    """
    try:
        return ALGOS[name]
    except KeyError:
        raise ZooError(
            f"unknown algorithm {name!r}{did_you_mean(name, ALGOS)}; valid algorithms: {', '.join(ALGOS)}"
        ) from None


def method_label(algo: str, hyperparams: dict[str, Any]) -> str:
    """The paper's method name of a run, from what actually ran.

    A run of ``mqf`` with ``--hyperparams mixer:qmix`` is labelled ``MQF-QMIX``
    (``MQF-QMIX-softmax`` with the softmax mixing weights, a different method), and
    one of ``maddpg`` with ``reward:team`` ``MADDPG-Team``, so plots and
    reports group runs by the method, not by the folder they were logged in.

    :param algo: registered algorithm name
    :param hyperparams: the run's hyperparameters (``mixer`` and its ``weights`` / ``reward`` decide the variant)
    """
    spec = ALGOS.get(algo)
    if spec is None:
        return algo
    if algo.endswith("_authors"):  # a preset of settings, not one constructor argument: its own label
        return spec.label
    if spec.class_path == "sb3_mqf:MQF":
        if str(hyperparams.get("mixer", "vdn")) != "qmix":
            return "MQF"
        mixer_kwargs = hyperparams.get("mixer_kwargs") or {}
        softmax = isinstance(mixer_kwargs, dict) and mixer_kwargs.get("weights") == "softmax"
        return "MQF-QMIX-softmax" if softmax else "MQF-QMIX"
    if spec.class_path == "sb3_mqf:MADDPG":
        return "MADDPG-Team" if str(hyperparams.get("reward", "individual")) == "team" else "MADDPG-Ind"
    if spec.class_path == "sb3_mqf:MATD3":
        return "MATD3-Team" if str(hyperparams.get("reward", "individual")) == "team" else "MATD3-Ind"
    return spec.label
