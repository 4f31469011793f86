"""``sb3-mqf``: the experiment pipeline's command line (``train``, ``evaluate``, ``plot``, ``report``).

Flags are named as rl-baselines3-zoo names them (``--algo``, ``--env``, ``-n``,
``--seed``, ``-f/--log-folder``, ``--hyperparams``, ``--conf-file``,
``--eval-freq``, ``--eval-episodes``, ``--save-freq``, ``-tb``, ``--device``,
``--progress``, ``--env-kwargs``), plus ``--seeds`` / ``--n-jobs`` for several
seeds in parallel processes, ``--resume`` and ``--keep-checkpoints``. Every user error ends in one line on stderr and
exit status 2, never a traceback. ``python -m sb3_mqf.zoo`` runs the same command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.evaluate import evaluate_command
from sb3_mqf.zoo.plot import plot_command
from sb3_mqf.zoo.report import report_command
from sb3_mqf.zoo.train import train

__all__ = ["build_parser", "main"]

#: Exit status of every user error.
USAGE_ERROR = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but its errors are one line (``prog: error: message``) like the pipeline's own."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(USAGE_ERROR)


def _add_train(sub: Any) -> None:
    p = sub.add_parser(
        "train",
        help="train an algorithm on an env with its zoo_configs/ hyperparameters",
        description="Train one run per seed. Counts (-n, --eval-freq, --save-freq and the YAML's n_timesteps, "
        "learning_starts, buffer_size) are environment steps; the run's config.yml also gives them in SB3 "
        "timesteps.",
    )
    p.add_argument("--algo", help=f"algorithm: {', '.join(ALGOS)}")
    p.add_argument(
        "--env",
        help="env id, e.g. LandmarkCapture-2A2L-v0 (Pendulum-v1 for qf), or any PettingZoo parallel env "
        "with homogeneous Box spaces as module:callable, e.g. mpe2.simple_spread_v3:parallel_env",
    )
    p.add_argument(
        "--env-kwargs",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="env constructor arguments over the entry's env_kwargs, e.g. continuous_actions:True N:2",
    )
    p.add_argument(
        "-n",
        "--n-timesteps",
        type=int,
        default=None,
        help="training budget in environment steps; below the YAML's n_timesteps the schedules keep their "
        "full-budget lengths (the full run stopped early; see config.yml's schedules)",
    )
    p.add_argument("--seed", type=int, default=-1, help="random seed (-1: draw one; saved in config.yml)")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help="several seeds, one run each")
    p.add_argument("--n-jobs", type=int, default=1, help="runs trained in parallel processes (with --seeds)")
    p.add_argument("-f", "--log-folder", default="logs", help="log folder (default: logs)")
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help='override YAML keys, e.g. learning_rate:0.0005 mixer:qmix policy_kwargs:"dict(net_arch=[64])"',
    )
    p.add_argument("-conf", "--conf-file", default=None, help="YAML file instead of zoo_configs/<algo>.yml")
    p.add_argument(
        "--eval-freq", type=int, default=10_000, help="evaluate every N env steps (<= 0: at the end)"
    )
    p.add_argument("--eval-episodes", type=int, default=10, help="greedy test episodes per evaluation")
    p.add_argument("--save-freq", type=int, default=None, help="checkpoint every N env steps (atomic)")
    p.add_argument(
        "--keep-checkpoints",
        type=int,
        default=None,
        metavar="K",
        help="with --save-freq, also keep the last K checkpoints as rl_model_<N>_steps.zip, N in "
        "environment steps (0: all; default: only the rotating checkpoint.zip)",
    )
    p.add_argument(
        "-tb",
        "--tensorboard-log",
        nargs="?",
        const="",
        default=None,
        metavar="DIR",
        help="TensorBoard events: bare -tb writes <run>/tb, -tb DIR writes DIR/<env>/<algo>_<n>",
    )
    p.add_argument("--device", default="auto", help="torch device (auto, cpu, cuda)")
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="SB3 progress bar (default: on in a terminal, off with --n-jobs > 1)",
    )
    p.add_argument(
        "--resume",
        nargs="?",
        const="",
        default=None,
        metavar="RUN_DIR",
        help="continue a stopped run (model, replay buffer, step counter); without RUN_DIR the latest "
        "run of --algo on --env (of each --seeds)",
    )
    p.add_argument("--save-replay-buffer", action="store_true", help="keep the replay buffer after the run")
    p.add_argument("--log-interval", type=int, default=-1, help="episodes between SB3 logs (-1: default)")
    p.add_argument("--verbose", type=int, default=1, help="0 quiet, 1 SB3 logs and evaluations")
    p.set_defaults(func=_train)


def _train(args: argparse.Namespace) -> int:
    if args.resume is None and (not args.algo or not args.env):
        raise ZooError("train needs --algo and --env (or --resume RUN_DIR)")
    if args.n_jobs < 1:
        raise ZooError(f"--n-jobs must be >= 1, got {args.n_jobs}")
    if args.eval_episodes < 1:
        raise ZooError(f"--eval-episodes must be >= 1, got {args.eval_episodes}")
    if args.save_freq is not None and args.save_freq <= 0:
        raise ZooError(f"--save-freq must be positive, got {args.save_freq}")
    if args.keep_checkpoints is not None:
        if args.keep_checkpoints < 0:
            raise ZooError(f"--keep-checkpoints must be >= 0 (0: keep all), got {args.keep_checkpoints}")
        if args.resume is not None:
            raise ZooError("--keep-checkpoints is set when a run starts; a resumed run keeps its own")
        if args.save_freq is None:
            raise ZooError("--keep-checkpoints needs --save-freq N (the checkpoint period in env steps)")
    if args.resume is not None and args.env_kwargs:
        raise ZooError(
            "--env-kwargs is set when a run starts; a resumed run rebuilds the env of its config.yml"
        )
    if args.progress is None:
        args.progress = sys.stdout.isatty()
    return train(args)


def _add_evaluate(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help="evaluate a trained run greedily and print team reward and metrics with 95%% CIs",
        description="Greedy test episodes of a run's final model (the paper uses 10 000). Prints the mean "
        "and the 95% t-interval over episodes of the team reward and the scenario's metrics, and writes "
        "them to <run>/final_evaluation.json (used by `report`); those of --load-best and --load-checkpoint "
        "go to <run>/evaluation_<model>.json, which `report` does not read.",
    )
    p.add_argument("run_dir", nargs="?", default=None, help="run folder (or --algo/--env/--exp-id)")
    p.add_argument("--algo", default=None)
    p.add_argument("--env", default=None)
    p.add_argument("--exp-id", type=int, default=0, help="run number (0: the latest)")
    p.add_argument("-f", "--log-folder", default="logs")
    p.add_argument("-n", "--n-episodes", type=int, default=100, help="test episodes (default 100)")
    p.add_argument("--n-envs", type=int, default=1, help="env copies playing episodes in parallel")
    p.add_argument("--seed", type=int, default=0, help="seed of the test env")
    p.add_argument("--gif", default=None, metavar="PATH", help="also write an animation of one episode")
    p.add_argument("--fps", type=int, default=20, help="frames per second of --gif")
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--checkpoint", action="store_true", help="evaluate checkpoint.zip, not the final model"
    )
    which.add_argument(
        "--load-checkpoint",
        type=int,
        default=None,
        metavar="STEPS",
        help="evaluate rl_model_<STEPS>_steps.zip (STEPS in env steps; train with --keep-checkpoints)",
    )
    which.add_argument("--load-best", action="store_true", help="evaluate best_model.zip")
    p.add_argument("--no-save", action="store_true", help="do not write final_evaluation.json")
    p.add_argument("--device", default="auto")
    p.set_defaults(func=evaluate_command)


def _add_plot(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="learning curves of an env: mean over seeds with 95%% CI band, one line per algorithm",
    )
    p.add_argument("--env", required=True, help="env id")
    p.add_argument("-f", "--log-folder", default="logs")
    p.add_argument("--algos", nargs="+", default=None, help="algorithms to plot (default: all with runs)")
    p.add_argument("--metric", default="reward", help="reward (team reward) or a metric such as success")
    p.add_argument("-o", "--output", default=None, help="PNG path (default <log_folder>/<env>_<metric>.png)")
    p.add_argument("--title", default=None)
    _add_include_unfinished(p)
    p.set_defaults(func=plot_command)


def _add_report(sub: Any) -> None:
    p = sub.add_parser(
        "report",
        help="the paper's Tables 1 and 2 as Markdown from run folders (mean +- 95%% CI over seeds)",
    )
    p.add_argument("-f", "--log-folder", default="logs")
    p.add_argument("--paper", action="store_true", help="put the paper's numbers beside ours")
    p.add_argument("--table", choices=("1", "2", "all"), default="all")
    p.add_argument("--env", nargs="+", default=None, help="only the columns of these env ids")
    p.add_argument("-o", "--output", default=None, help="Markdown file (default: print)")
    _add_include_unfinished(p)
    p.set_defaults(func=report_command)


def _add_include_unfinished(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--include-unfinished",
        action="store_true",
        help="also count runs that did not reach their budget (interrupted, killed); their method gets a *",
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``sb3-mqf`` parser with its four subcommands."""
    parser = _Parser(prog="sb3-mqf", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="{train,evaluate,plot,report}", parser_class=_Parser)
    sub.required = True
    _add_train(sub)
    _add_evaluate(sub)
    _add_plot(sub)
    _add_report(sub)
    return parser


def main(argv: Sequence[str] | None = None, callbacks: Sequence[Any] | None = None) -> int:
    """Run ``sb3-mqf``; returns the exit status of a completed command.

    :param argv: arguments (default ``sys.argv[1:]``)
    :param callbacks: extra SB3 callbacks for ``train`` (for tests and embedding; not on the command line)
    :raises SystemExit: status 2 with one line on stderr on any user error
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv[1:]
    args.callbacks = list(callbacks or [])
    try:
        return int(args.func(args))
    except ZooError as exc:
        print(f"sb3-mqf {args.command}: error: {exc}", file=sys.stderr)
        raise SystemExit(USAGE_ERROR) from None
