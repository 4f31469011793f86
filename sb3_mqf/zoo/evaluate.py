"""``sb3-mqf evaluate``: greedy test episodes of a trained run, with 95% confidence intervals.

The paper's final numbers average 10 000 greedy test episodes after
training; the default here is 100 (``-n 10000`` for the paper's protocol).
The interval is Student's t over episodes (:func:`sb3_mqf.zoo.stats.mean_ci`).
The result also goes to ``<run>/final_evaluation.json``, which
``sb3-mqf report`` prefers over the last training-time evaluation. The
evaluation of another model of the run (``--load-best``: ``best_model.zip``;
``--load-checkpoint N``: ``rl_model_<N>_steps.zip``) goes to
``<run>/evaluation_<model>.json`` instead, so ``report`` only ever uses the
final model's (:func:`~sb3_mqf.zoo.run_folder.evaluation_file`).

Three protocols (``--protocol``, :data:`PROTOCOLS`):

- ``starts`` (the default): ``--n-envs`` env copies (a walker copy gives all its
  episodes one start, so ``-n 100 --n-envs 100`` is 100 starts), greedy over the
  policy's *fixed* candidate set (``predict(deterministic=True)``), written to
  ``final_evaluation.json``; copy ``c`` starts from ``seed + c``.
- ``authors``: as the authors' walker code tests, one env copy seeded once with
  ``seed`` (one walker start per run), 10 episodes by default, greedy over a
  *fresh* candidate set at every step (no epsilon), torch's generator seeded
  with ``seed`` so the draws repeat; written to ``final_evaluation_authors.json``,
  which ``report --protocol authors`` reads. Methods without candidate sets (the DDPG
  family) act as under ``starts``.
- ``stochastic`` (rl-zoo's ``--stochastic``): as ``starts``, but acting as in training
  (``predict(deterministic=False)``: epsilon at its final value, fresh candidates), written
  to ``final_evaluation_stochastic.json``.

Each file records the protocol, the env copies and the base seed they were
really reset with (``env_seed``), the candidate set (``fixed``, ``fresh``, or
``null`` for an actor), the team return of every episode (``episode_returns``) and the
scenario's metrics of every episode (``episode_metrics``), so any interval can be recomputed.
``--all-seeds`` evaluates the latest run of every seed of ``--algo`` on ``--env``.

After the test episodes, ``--gif``, ``--video`` (an MP4 in ``<run>/videos/``) and ``--render``
(a live window; off by default, ``--no-render`` being rl-zoo's spelling of that) play one env copy
once more and show its captioned frames (:func:`record_episodes`, :mod:`sb3_mqf.zoo.recording`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.common.evaluation import collect_episodes
from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.build import build_vec_env, check_device
from sb3_mqf.zoo.checkpoints import load_algorithm
from sb3_mqf.zoo.env_ids import check_run_env
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.evaluations import final_evaluation, summarize
from sb3_mqf.zoo.recording import (
    Playback,
    Sink,
    add_recording_arguments,
    check_recording,
    play,
    record,
)
from sb3_mqf.zoo.run_folder import (
    BEST_MODEL,
    CHECKPOINT,
    FINAL_EVALUATION,
    RunFolder,
    evaluation_file,
    history_file,
    model_file,
)
from sb3_mqf.zoo.runs import find_run, latest_run_of_each_seed

__all__ = [
    "PROTOCOLS",
    "FreshCandidates",
    "add_evaluate_parser",
    "choose_model",
    "default_episodes",
    "evaluate_command",
    "evaluate_episodes",
    "evaluate_run",
    "load_model",
    "record_episodes",
]

#: ``--protocol`` -> what it plays (see the module docstring).
PROTOCOLS = {
    "starts": "--n-envs env copies (one walker start each), the fixed candidate set",
    "authors": "one env copy (one start per run), fresh candidate actions at every step",
    "stochastic": "--n-envs env copies, the policy's training-time action (rl-zoo's --stochastic): "
    "epsilon at its final value and fresh candidates for the Q-functionals",
}
#: Test episodes when ``-n`` is not given: the default here, and the authors' 10.
_DEFAULT_EPISODES = {"starts": 100, "authors": 10, "stochastic": 100}


def default_episodes(protocol: str) -> int:
    """``-n``'s default under ``protocol``: 100, or the authors' 10 test episodes."""
    return _DEFAULT_EPISODES[protocol]


def _check_protocol(protocol: str, n_envs: int) -> None:
    """:raises ZooError: an unknown protocol, or ``authors`` with more than one env copy"""
    if protocol not in PROTOCOLS:
        raise ZooError(f"unknown protocol {protocol!r}; valid protocols: {', '.join(PROTOCOLS)}")
    if protocol == "authors" and n_envs != 1:
        raise ZooError(
            f"--protocol authors plays one env copy (one start per run, as the authors' code); "
            f"got --n-envs {n_envs}: leave --n-envs out or set it to 1"
        )


class FreshCandidates:
    """Greedy actions of a Q-functional model over a fresh candidate set at every call.

    ``model.predict(deterministic=True)`` maximises over the policy's fixed
    evaluation set; the authors' test episodes draw new uniform candidates at every
    step. The policy's own ``predict(deterministic=False)`` does that
    (:meth:`~sb3_mqf.qf.policies.QFunctionalPolicy.greedy` over
    ``sampler.sample()``): the algorithm's epsilon-greedy exploration lives in the
    algorithm's ``predict``, which is bypassed, so the action is greedy. Each call
    draws one set shared by all agents of the batch; the draws come from torch's
    global generator (:func:`evaluate_episodes` seeds it).

    :param model: a trained algorithm whose policy is a
        :class:`~sb3_mqf.qf.policies.QFunctionalPolicy`
    """

    def __init__(self, model: Any):
        self.model = model

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        return self.model.policy.predict(observation, state, episode_start, deterministic=False)


def choose_model(
    run_dir: str | Path,
    config: dict[str, Any],
    checkpoint: bool = False,
    load_checkpoint: int | None = None,
    load_best: bool = False,
) -> str:
    """The model file to evaluate: the final model, ``checkpoint.zip``, ``rl_model_<N>_steps.zip`` or
    ``best_model.zip``.

    :raises ZooError: a history checkpoint or best model the run does not have (listing the steps it has)
    """
    folder = RunFolder(run_dir)
    if load_best:
        if not folder.best_model.is_file():
            raise ZooError(f"{folder}: no {BEST_MODEL} (written at each new best evaluation during training)")
        return BEST_MODEL
    if load_checkpoint is not None:
        name = history_file(load_checkpoint)
        if not (folder.path / name).is_file():
            steps = ", ".join(str(n) for n, _ in folder.history())
            have = (
                f"available steps: {steps}"
                if steps
                else "it has none (train with --save-freq N --keep-checkpoints K)"
            )
            raise ZooError(f"{folder}: no {name}; {have}")
        return name
    return CHECKPOINT if checkpoint else model_file(config["env"])


def load_model(
    run_dir: Path,
    config: dict[str, Any],
    env: Any,
    checkpoint: bool = False,
    device: str = "auto",
    model: str | None = None,
) -> Any:
    """Load the run's final model (``<env_id>.zip``), its ``checkpoint.zip``, or the file ``model``."""
    name = model or (CHECKPOINT if checkpoint else model_file(config["env"]))
    path = run_dir / name
    final = name == model_file(config["env"])
    unfinished = config.get("status") != "complete"
    if not path.is_file():
        hint = " (the run has not finished; try --checkpoint)" if final and unfinished else ""
        raise ZooError(f"{run_dir}: no model file {path.name}{hint}")
    if final:
        advice = "evaluate its checkpoint with --checkpoint, or train the run again"
    elif name == CHECKPOINT:
        advice = "evaluate the final model (drop --checkpoint), or train --resume (it falls back on checkpoint.prev.zip)"
    else:  # --load-best / --load-checkpoint: a file train --resume does not restore
        advice = f"evaluate the final model (drop the option that chose {name})"
    return load_algorithm(get_algo(config["algo"]).load_class(), path, advice, env=env, device=device)


@contextmanager
def _playing(
    run_dir: str | Path,
    protocol: str,
    n_envs: int,
    seed: int,
    device: str,
    model: str | None,
    sample_seed: int | None = None,
    render_mode: str | None = None,
) -> Iterator[tuple[Any, Any, bool]]:
    """``(actor, env, candidates)``: ``n_envs`` env copies of the run (closed on exit), seeded ``seed``
    after its model ``model`` is loaded onto them, what acts on them under ``protocol`` (:func:`_actor`,
    torch seeded ``sample_seed``, default ``seed``), and whether that model has candidate sets."""
    _check_protocol(protocol, n_envs)
    folder = RunFolder(run_dir)
    config = folder.load_config()
    env = build_vec_env(config["algo"], config["env"], config["hyperparams"], n_envs, seed, render_mode)
    try:
        loaded = load_model(folder.path, config, env, device=device, model=model)
        env.seed(seed)  # undo the load's reseeding: the starts are --seed's
        actor, candidates = _actor(loaded, protocol, seed if sample_seed is None else sample_seed)
        yield actor, env, candidates
    finally:
        env.close()


def evaluate_episodes(
    run_dir: str | Path,
    n_episodes: int = 100,
    n_envs: int = 1,
    seed: int = 0,
    checkpoint: bool = False,
    device: str = "auto",
    model: str | None = None,
    protocol: str = "starts",
    sample_seed: int | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Play the greedy test episodes of a run under ``protocol``.

    Loading a model with an env reseeds that env with the run's training seed (SB3's
    ``_setup_model`` calls ``set_random_seed(model.seed)``, which calls ``env.seed``), so the
    copies are seeded again with ``seed`` after the load: copy ``c`` starts from ``seed + c``.
    (Before this was done, up to commit ``64864dc``, ``starts`` played ``<training seed> + c``,
    which on the walkers made copy 0 the training run's own start; ``env_seed`` in the
    files says which.) The base seed the copies were reset with is returned as ``env_seed``.

    :param sample_seed: ``authors`` only: the seed of torch's global generator, which draws the
        fresh candidate sets (default ``seed``); as under ``starts``, loading the model has already
        reseeded torch, NumPy and ``random`` with the run's training seed
    :return: ``({"reward": [n], "length": [n], <metric>: [n], ...}, {"candidate_set", "env_seed"})``,
        the candidate set being ``"fixed"``, ``"fresh"``, or ``None`` for a method that has none
        (an actor)
    :raises ZooError: an unknown protocol, or ``authors`` with ``n_envs != 1``
    """
    model = model or (CHECKPOINT if checkpoint else None)
    with _playing(run_dir, protocol, n_envs, seed, device, model, sample_seed) as (actor, env, candidates):
        episodes = collect_episodes(actor, env, n_episodes, deterministic=protocol != "stochastic")
    candidate_set = ("fixed" if protocol == "starts" else "fresh") if candidates else None
    return episodes, {"candidate_set": candidate_set, "env_seed": seed}


def evaluate_run(run_dir: str | Path, n_episodes: int = 100, **options: Any) -> dict[str, dict[str, float]]:
    """Greedy evaluation of a run: ``{name: {"mean", "ci95", "std", "n"}}`` for reward, length and metrics
    (:func:`evaluate_episodes`, which takes ``options``: ``n_envs``, ``seed``, ``checkpoint``, ``device``,
    ``model``, ``protocol``; :func:`summarize`)."""
    return summarize(evaluate_episodes(run_dir, n_episodes, **options)[0])


def _actor(loaded: Any, protocol: str, seed: int) -> tuple[Any, bool]:
    """What plays under ``protocol``: the model, or for ``authors`` its greedy action over fresh
    candidates (torch seeded with ``seed``, after the load's seeding); and whether it has candidates."""
    from sb3_mqf.qf.policies import QFunctionalPolicy

    candidates = isinstance(getattr(loaded, "policy", None), QFunctionalPolicy)
    if protocol == "authors" and candidates:
        import torch

        torch.manual_seed(seed)
        return FreshCandidates(loaded), candidates
    return loaded, candidates


def record_episodes(
    run_dir: str | Path,
    sinks: list[Sink],
    seed: int = 0,
    model_name: str | None = None,
    protocol: str = "starts",
    n_frames: int | None = None,
    device: str = "auto",
) -> Playback:
    """Play one env copy (seed ``seed``) acting as ``protocol`` does and send its captioned frames
    (``render_mode="rgb_array"``) to ``sinks``: one episode, or ``n_frames`` frames
    (:func:`~sb3_mqf.zoo.recording.play`). The sinks are closed, a failure leaving no half-written file."""
    complete = False
    try:
        playing = _playing(run_dir, protocol, 1, seed, device, model_name, render_mode="rgb_array")
        with playing as (actor, env, _):
            played = play(actor, env, sinks, n_frames, deterministic=protocol != "stochastic")
        complete = True
        return played
    finally:
        for sink in sinks:
            sink.close(complete)


def _fmt(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.4g}" if abs(value) < 1e4 else f"{value:.6g}"


def add_evaluate_parser(sub: Any) -> None:
    """Add ``evaluate`` and its flags to the CLI's subparsers (``sub``)."""
    p = sub.add_parser(
        "evaluate",
        help="evaluate a trained run greedily and print team reward and metrics with 95%% CIs",
        description="Greedy test episodes of a run's final model (the paper uses 10 000). Prints the mean "
        "and the 95% t-interval over episodes of the team reward and the scenario's metrics, and writes "
        "them to <run>/final_evaluation.json (used by `report`); those of --load-best and --load-checkpoint "
        "go to <run>/evaluation_<model>.json, which `report` does not read. --protocol authors plays the "
        "authors' walker test instead (one env copy, so one start per run; 10 episodes; fresh candidate "
        "actions at every step) and writes <run>/final_evaluation_authors.json, which `report --protocol authors` reads.",
    )
    p.add_argument("run_dir", nargs="?", default=None, help="run folder (or --algo/--env/--exp-id)")
    p.add_argument("--algo", default=None)
    p.add_argument("--env", default=None)
    p.add_argument("--exp-id", type=int, default=0, help="run number (0: the latest)")
    p.add_argument(
        "--all-seeds",
        action="store_true",
        help="with --algo/--env: evaluate the latest run of every seed (train --seeds makes one per seed)",
    )
    p.add_argument("-f", "--log-folder", default="logs")
    p.add_argument(
        "-n",
        "--n-episodes",
        type=int,
        default=None,
        help="test episodes (default 100; 10 with --protocol authors)",
    )
    p.add_argument("--n-envs", type=int, default=1, help="env copies playing episodes in parallel")
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the test env copies (copy c: seed + c; final_evaluation.json records it as env_seed), "
        "and with --protocol authors of torch, which draws the candidate actions",
    )
    p.add_argument(
        "--protocol",
        choices=list(PROTOCOLS),
        default="starts",
        help="starts (default): --n-envs copies, one walker start each, the policy's fixed candidate set, "
        "to final_evaluation.json; authors: the authors' walker test, one env copy (one start per run), "
        "fresh candidate actions at every step, no epsilon, to final_evaluation_authors.json "
        "(--n-envs must be 1); stochastic (= --stochastic): acting as in training, to "
        "final_evaluation_stochastic.json",
    )
    p.add_argument(
        "--stochastic",
        action="store_true",
        help="rl-zoo's: act as in training (epsilon, fresh candidates) = --protocol stochastic, "
        "written to final_evaluation_stochastic.json",
    )
    add_recording_arguments(p)
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--checkpoint",
        "--load-last-checkpoint",
        dest="checkpoint",
        action="store_true",
        help="evaluate the last checkpoint (checkpoint.zip), not the final model",
    )
    which.add_argument(
        "--load-checkpoint",
        type=int,
        default=None,
        metavar="STEPS",
        help="evaluate rl_model_<STEPS>_steps.zip (STEPS in env steps; train with --keep-checkpoints)",
    )
    which.add_argument("--load-best", action="store_true", help="evaluate best_model.zip")
    p.add_argument(
        "--no-save", action="store_true", help="do not write final_evaluation.json (or the protocol's file)"
    )
    p.add_argument("--device", default="auto")
    p.add_argument(
        "--trust-env",
        action="store_true",
        help="import the env factory a run folder's config.yml names even from a package other than "
        "pettingzoo, mpe2 or sb3_mqf (importing a module runs its code)",
    )
    p.set_defaults(func=evaluate_command)


def evaluate_command(args: Any) -> int:
    """Run ``sb3-mqf evaluate`` from parsed arguments: one run, or with ``--all-seeds`` the
    latest run of every seed (as ``train --seeds`` made them), one after the other."""
    if args.run_dir is not None:
        if getattr(args, "all_seeds", False):
            raise ZooError("--all-seeds takes --algo and --env (with -f), not a run folder")
        given = (
            ("--algo", args.algo),
            ("--env", args.env),
            ("--exp-id", args.exp_id),
            ("-f", args.log_folder != "logs"),
        )
        if finders := [flag for flag, value in given if value]:
            raise ZooError(
                f"{', '.join(finders)}: these find a run; {args.run_dir} names it already (drop them, or "
                "drop the run folder)"
            )
        run_dirs = [Path(args.run_dir)]
    elif args.algo and args.env:
        get_algo(args.algo)
        if getattr(args, "all_seeds", False):
            run_dirs = latest_run_of_each_seed(args.log_folder, args.algo, args.env)
        else:
            run_dirs = [find_run(args.log_folder, args.algo, args.env, args.exp_id)]
    else:
        raise ZooError(
            "evaluate needs a run folder, or --algo and --env (with -f and --exp-id or --all-seeds)"
        )
    if getattr(args, "stochastic", False):
        if args.protocol not in ("starts", "stochastic"):
            raise ZooError(f"--stochastic is --protocol stochastic, not {args.protocol}: give one of them")
        args.protocol = "stochastic"
    check_recording(args)
    if args.gif and len(run_dirs) > 1:
        raise ZooError("--gif writes one file: evaluate one run (--exp-id), not --all-seeds")
    return max(_evaluate_run_dir(args, run_dir) for run_dir in run_dirs)


def _evaluate_run_dir(args: Any, run_dir: Path) -> int:
    protocol = getattr(args, "protocol", "starts")
    n_episodes = default_episodes(protocol) if args.n_episodes is None else args.n_episodes
    if n_episodes < 1 or args.n_envs < 1:
        raise ZooError("--n-episodes and --n-envs must be >= 1")
    if args.seed < 0:
        raise ZooError(f"--seed must be >= 0 (the copies' seeds are seed + copy), got {args.seed}")
    _check_protocol(protocol, args.n_envs)
    check_device(args.device)
    import torch

    # Acting on a few env copies is a batch of a few rows: extra threads only add synchronisation
    # (5x slower on a loaded 2-core machine).
    torch.set_num_threads(1)
    folder = RunFolder(run_dir)
    config = folder.load_config()
    check_run_env(str(config.get("env", "")), run_dir, getattr(args, "trust_env", False))
    load_checkpoint, load_best = getattr(args, "load_checkpoint", None), getattr(args, "load_best", False)
    model_name = choose_model(run_dir, config, args.checkpoint, load_checkpoint, load_best)
    episodes, played = evaluate_episodes(
        run_dir, n_episodes, args.n_envs, args.seed, False, args.device, model_name, protocol
    )
    candidate_set = played["candidate_set"]
    summary = summarize(episodes)
    print(
        f"{config.get('label', config['algo'])} on {config['env']} (seed {config['seed']}, {run_dir}, {model_name}):"
    )
    how = "fresh candidate actions at every step" if candidate_set == "fresh" else "its actor"
    played_as = {
        "starts": "greedy episodes",
        "stochastic": "episodes acting as in training (protocol stochastic)",
        "authors": f"greedy episodes on one env copy (seed {args.seed}, {how}; protocol {protocol})",
    }[protocol]
    print(f"{n_episodes} {played_as}, mean +- 95% CI (Student's t over episodes)")
    width = max(len(name) for name in summary)
    for name, s in summary.items():
        label = "team reward" if name == "reward" else name
        print(f"  {label:<{max(width, 11)}}  {_fmt(s['mean'])} +- {_fmt(s['ci95'])}")
    if not args.no_save:
        out = final_evaluation(
            episodes,
            summary,
            n_episodes=n_episodes,
            seed=args.seed,
            checkpoint=args.checkpoint,
            model=model_name,
            protocol=protocol,
            n_envs=args.n_envs,
            env_seed=played["env_seed"],
            candidate_set=candidate_set,
        )
        name = evaluation_file(model_name, config["env"], protocol)
        folder.write_final_evaluation(out, name)
        if protocol != "starts":
            print(f"wrote {run_dir / name} (report reads {FINAL_EVALUATION} only)")

    def play_into(sinks: list[Sink]) -> Playback:
        length = getattr(args, "video_length", None)
        return record_episodes(run_dir, sinks, args.seed, model_name, protocol, length, args.device)

    record(args, run_dir, config, model_name, protocol, play_into)
    status = folder.status(config)
    if status != "complete":
        print(f"note: {run_dir} is unfinished ({status}); report and plot leave it out", file=sys.stderr)
    return 0
