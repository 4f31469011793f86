"""sb3-mqf: the experiment pipeline's command line (train, evaluate, plot, report, optimize, sweep).

Flags are named as rl-baselines3-zoo names them (``--algo``, ``--env``, ``-n``,
``--seed``, ``-f/--log-folder``, ``--hyperparams``, ``--conf-file``,
``--eval-freq``, ``--eval-episodes``, ``--save-freq``, ``-tb``, ``--device``,
``--progress``, ``--env-kwargs``), plus ``--seeds`` / ``--n-jobs`` for several
seeds in parallel processes, ``-i``, ``--vec-env``, ``-uuid``, ``--resume`` and ``--keep-checkpoints``. Every user error ends in one line on stderr and
exit status 2, never a traceback. ``python -m sb3_mqf.zoo`` runs the same command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.build import VEC_ENVS
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.evaluate import add_evaluate_parser
from sb3_mqf.zoo.job import check_job_options
from sb3_mqf.zoo.optimize import optimize_command
from sb3_mqf.zoo.plot import plot_command
from sb3_mqf.zoo.report import report_command
from sb3_mqf.zoo.study import PRUNERS, SAMPLERS
from sb3_mqf.zoo.sweep import DEFAULT_MAX_RETRIES, sweep_command
from sb3_mqf.zoo.tracking import TRACKERS
from sb3_mqf.zoo.train import EVAL_EPISODES, EVAL_FREQ, train

__all__ = ["build_parser", "main"]

#: Exit status of every user error.
USAGE_ERROR = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but its errors are one line (``prog: error: message``) like the pipeline's own."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(USAGE_ERROR)


def _shared() -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """Options of train, optimize and sweep alike (``common``), and those of train and sweep (``runs``)."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-f", "--log-folder", default="logs", help="log folder (default: logs)")
    common.add_argument(
        "--env-kwargs",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="env constructor arguments over the entry's env_kwargs, e.g. continuous_actions:True N:2",
    )
    common.add_argument("--device", default="auto", help="torch device (auto, cpu, cuda)")
    runs = argparse.ArgumentParser(add_help=False)
    runs.add_argument(
        "--eval-freq", type=int, default=EVAL_FREQ, help="evaluate every N env steps (<= 0: at the end)"
    )
    runs.add_argument(
        "--eval-episodes", type=int, default=EVAL_EPISODES, help="greedy test episodes per evaluation"
    )
    return common, runs


def _add_train(sub: Any, common: argparse.ArgumentParser, runs: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "train",
        parents=[common, runs],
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
    p.add_argument(
        "--vec-env",
        choices=VEC_ENVS,
        default=None,
        help="where the n_envs copies run: dummy (this process, the default) or subproc (a process each: "
        "SuperSuit's pool in the agents layout, SB3's SubprocVecEnv otherwise); recorded in config.yml",
    )
    p.add_argument(
        "-i",
        "--trained-agent",
        default=None,
        metavar="PATH",
        help="start a new run from a saved agent: a model .zip or a run folder (its final model); its "
        "weights, optimiser and replay_buffer.npz of the same step; -n counts the steps added, "
        "learning_starts applies again, epsilon and lin_ schedules go on from the agent's env steps",
    )
    p.add_argument(
        "-uuid", "--uuid", action="store_true", help="append a UUID to the run folder: <env>_<n>_<uuid>"
    )
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help='override YAML keys, e.g. learning_rate:0.0005 mixer:qmix policy_kwargs:"dict(net_arch=[64])"',
    )
    p.add_argument("-conf", "--conf-file", default=None, help="YAML file instead of zoo_configs/<algo>.yml")
    p.add_argument(
        "--label",
        default=None,
        help='the runs\' name in plots and reports, for a variant of a method, e.g. "MQF (Huber)" with '
        "--hyperparams loss:huber (default: the method's name, from --algo and the settings that name it)",
    )
    p.add_argument(
        "--n-eval-envs",
        type=int,
        default=None,
        help="env copies playing the evaluation episodes (default: the YAML's n_eval_envs, else 1)",
    )
    p.add_argument(
        "--eval-env-kwargs",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="env arguments of the evaluation env only, over --env-kwargs (e.g. max_cycles:100)",
    )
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
    p.add_argument(
        "--num-threads",
        type=int,
        default=1,
        help="torch threads per run (default 1: at these network sizes more threads only wait on a busy "
        "core, 8-12x slower; 0: torch's default); recorded in config.yml under machine",
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="a progress bar in environment steps, one per seed with --n-jobs (default: on in a terminal)",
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
    p.add_argument(
        "--trust-env",
        action="store_true",
        help="import what a resumed run folder's config.yml names from other packages: an env factory "
        "outside pettingzoo, mpe2 and sb3_mqf, a callback class outside sb3_mqf and stable_baselines3 "
        "(importing a module runs its code)",
    )
    p.add_argument(
        "--track",
        nargs="+",
        choices=list(TRACKERS),
        default=None,
        help="log the config, SB3's scalars and the evaluations (by env step) to MLflow (default store: "
        "<run>/mlruns) and/or Weights & Biases (WANDB_MODE=offline works without a network); "
        "needs pip install sb3-mqf[track]",
    )
    p.add_argument(
        "--tracking-uri",
        default=None,
        metavar="URI",
        help="MLflow store of --track mlflow: a folder or any tracking URI (default: MLFLOW_TRACKING_URI, "
        "else <run>/mlruns)",
    )
    p.add_argument(
        "--wandb-project-name", default=None, help="W&B project of --track wandb (default: sb3-mqf)"
    )
    p.add_argument("--wandb-entity", default=None, help="W&B entity (team or user) of --track wandb")
    p.add_argument("--save-replay-buffer", action="store_true", help="keep the replay buffer after the run")
    p.add_argument("--log-interval", type=int, default=-1, help="episodes between SB3 logs (-1: default)")
    p.add_argument("--verbose", type=int, default=1, help="0 quiet, 1 SB3 logs and evaluations")
    p.set_defaults(func=_train)


def _train(args: argparse.Namespace) -> int:
    if args.resume is None and (not args.algo or not args.env):
        raise ZooError("train needs --algo and --env (or --resume RUN_DIR)")
    if args.n_jobs < 1:
        raise ZooError(f"--n-jobs must be >= 1, got {args.n_jobs}")
    check_job_options(args.eval_episodes, args.save_freq)
    if args.keep_checkpoints is not None:
        if args.keep_checkpoints < 0:
            raise ZooError(f"--keep-checkpoints must be >= 0 (0: keep all), got {args.keep_checkpoints}")
        if args.resume is not None:
            raise ZooError("--keep-checkpoints is set when a run starts; a resumed run keeps its own")
        if args.save_freq is None:
            raise ZooError("--keep-checkpoints needs --save-freq N (the checkpoint period in env steps)")
    if args.n_eval_envs is not None and args.n_eval_envs < 1:
        raise ZooError(f"--n-eval-envs must be >= 1, got {args.n_eval_envs}")
    if args.label is not None:
        if args.resume is not None:
            raise ZooError("--label is set when a run starts; a resumed run keeps its own")
        if not args.label.strip() or any(c in args.label for c in "|\n"):
            raise ZooError(f"--label {args.label!r}: give a name without '|' or line breaks (a table cell)")
    if args.resume is not None and (args.trained_agent or args.uuid):
        raise ZooError("-i/--trained-agent and -uuid start a new run; --resume continues its own folder")
    if args.resume is not None and (args.env_kwargs or args.eval_env_kwargs or args.n_eval_envs is not None):
        raise ZooError(
            "--env-kwargs, --eval-env-kwargs and --n-eval-envs are set when a run starts; a resumed run "
            "rebuilds the envs of its config.yml"
        )
    if args.progress is None:
        args.progress = sys.stdout.isatty()
    return train(args)


def _add_plot(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="learning curves per env: mean over seeds with its 95%% t band, one line per algorithm, "
        "the paper's final values as markers",
    )
    p.add_argument("--env", default=None, help="env id (default: one PNG per env with runs)")
    p.add_argument(
        "-f",
        "--log-folder",
        nargs="+",
        default=["logs"],
        help="log folder, or several whose runs are drawn together",
    )
    p.add_argument("--algos", nargs="+", default=None, help="algorithms to plot (default: all with runs)")
    p.add_argument("--metric", default="reward", help="reward (team reward) or a metric such as success")
    p.add_argument(
        "-o",
        "--output",
        default=None,
        help="PNG path, or a folder for one PNG per env (default <first log folder>/<env>_<metric>.png)",
    )
    p.add_argument("--title", default=None)
    _add_include_unfinished(p)
    p.set_defaults(func=plot_command)


def _add_report(sub: Any) -> None:
    p = sub.add_parser(
        "report",
        help="the paper's Tables 1 and 2, and a table per other env, as Markdown from run folders "
        "(mean +- 95%% t interval over seeds)",
    )
    p.add_argument(
        "-f",
        "--log-folder",
        nargs="+",
        default=["logs"],
        help="log folder, or several whose runs are pooled (e.g. a baseline's and a study's)",
    )
    p.add_argument("--paper", action="store_true", help="put the paper's numbers beside ours")
    p.add_argument("--table", choices=("1", "2", "all"), default="all")
    p.add_argument(
        "--env", nargs="+", default=None, help="only the columns of these env ids (any env with runs)"
    )
    p.add_argument(
        "--statistics",
        action="store_true",
        help="also the IQM tables (a bootstrap interval at 5+ seeds), sample efficiency and training "
        "time, MQF against IQF and the paper's best DDPG-family method per scenario (Welch, Mann-Whitney), "
        "and across scenarios P(MQF > IQF), P(MQF > best DDPG) and normalised IQM (measures a random "
        "policy once per scenario into <first log folder>/random_policy.json)",
    )
    p.add_argument(
        "--per-seed", action="store_true", help="also each run's final values, one row per method and seed"
    )
    p.add_argument(
        "--protocol",
        choices=("starts", "authors", "stochastic"),
        default="starts",
        help="which final evaluation a run's value is: final_evaluation.json (starts, the default), "
        "final_evaluation_authors.json (evaluate --protocol authors: one start, fresh candidates) or "
        "final_evaluation_stochastic.json (evaluate --stochastic); runs without that file are left out and named",
    )
    p.add_argument(
        "--against",
        nargs="+",
        default=None,
        metavar="METHOD",
        help="also every method against these (labels as the tables name them, e.g. MQF-authors MQF): the "
        "difference of team reward with Welch's interval and p, P(> IQF), steps to 90%% of the paper's MQF",
    )
    p.add_argument("-o", "--output", default=None, help="Markdown file (default: print)")
    _add_include_unfinished(p)
    p.set_defaults(func=report_command)


def _add_optimize(sub: Any, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "optimize",
        parents=[common],
        help="search hyperparameters with Optuna; writes the best as a zoo_configs entry",
        description="Hyperparameter search (Optuna) over the algorithm's search space "
        "(sb3_mqf/zoo/search_spaces.py), starting from its zoo_configs/ entry; --hyperparams fixes keys. "
        "Each trial trains -n env steps in this process, with --n-evaluations greedy evaluations reported "
        "to the pruner. Workers started with the same --study-name and --storage share one study. Writes "
        "best.yml, trials.csv and Optuna's plots to <log_folder>/optimize/<algo>_<env>_<study>/.",
    )
    p.add_argument("--algo", required=True, help=f"algorithm: {', '.join(ALGOS)}")
    p.add_argument("--env", required=True, help="env id (or module:callable, as for train)")
    p.add_argument(
        "-n",
        "--n-timesteps",
        type=int,
        default=None,
        help="budget of each trial in env steps (default: the entry's)",
    )
    p.add_argument("--n-trials", type=int, default=10, help="trials this worker runs (default 10)")
    p.add_argument(
        "--max-total-trials",
        type=int,
        default=None,
        help="at most this many finished (complete or pruned) trials in the study over all its workers",
    )
    p.add_argument(
        "--no-optim-plots",
        dest="optim_plots",
        action="store_false",
        help="do not write Optuna's plots (history, importances, intermediate values)",
    )
    p.add_argument(
        "--n-startup-trials", type=int, default=5, help="random trials before the sampler and pruner start"
    )
    p.add_argument("--sampler", choices=SAMPLERS, default="tpe", help="tpe (default), random or cmaes")
    p.add_argument("--pruner", choices=PRUNERS, default="median", help="median (default), halving or none")
    p.add_argument(
        "--n-evaluations", type=int, default=10, help="greedy evaluations per trial (evenly spaced)"
    )
    p.add_argument("--eval-episodes", type=int, default=5, help="greedy episodes per evaluation")
    p.add_argument(
        "--last-evaluations", type=int, default=3, help="the objective averages this many last evaluations"
    )
    p.add_argument(
        "--metric", default="reward", help="reward (team reward, default) or a metric such as success"
    )
    p.add_argument("--study-name", default="study", help="the study's name (default: study)")
    p.add_argument(
        "--storage",
        default=None,
        help="Optuna storage: an RDB URL (sqlite:///x.db, postgresql://...), journal:PATH or a .log file "
        "(journal), or a .db file (default: study.db in the search folder)",
    )
    p.add_argument("--n-jobs", type=int, default=1, help="trials run in parallel threads of this worker")
    p.add_argument("--seed", type=int, default=-1, help="sampler and training seed (-1: draw one)")
    p.add_argument(
        "--optimization-log-path",
        default=None,
        metavar="PATH",
        help="keep each trial's run (monitor files, evaluations, final model, trial.yml) in PATH/trial_<n>/ "
        "(default: only its evaluations, in <search folder>/trials/trial_<n>/)",
    )
    p.add_argument(
        "--hyperparams", nargs="+", default=None, metavar="KEY:VALUE", help="keys fixed, not searched"
    )
    p.add_argument("-conf", "--conf-file", default=None, help="YAML file instead of zoo_configs/<algo>.yml")
    p.add_argument(
        "--verbose",
        type=int,
        default=1,
        help="0 the summary only, 1 also a line per trial, 2 also Optuna's logs",
    )
    p.set_defaults(func=optimize_command)


def _add_sweep(sub: Any, common: argparse.ArgumentParser, runs: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "sweep",
        parents=[common, runs],
        help="a grid of train runs (algos x envs x seeds x --grid) as Ray tasks, on this machine or a Ray cluster",
        description="Train every cell of --algos x --envs x --seeds (x the --grid values) as a Ray task, one CPU and one ordinary "
        "run folder per run. A run whose worker dies is retried from its last checkpoint; running the same "
        "command again skips complete runs and resumes the others. Ends with `report` over -f. Needs Ray: "
        "pip install 'sb3-mqf[distributed]'.",
    )
    p.add_argument("--algos", nargs="+", required=True, help=f"algorithms: {', '.join(ALGOS)}")
    p.add_argument("--envs", nargs="+", required=True, help="env ids")
    p.add_argument("--seeds", type=int, nargs="+", required=True, help="seeds, one run per cell each")
    p.add_argument("-n", "--n-timesteps", type=int, default=None, help="budget in env steps (as train)")
    p.add_argument(
        "--hyperparams", nargs="+", default=None, metavar="KEY:VALUE", help="override YAML keys (as train)"
    )
    p.add_argument(
        "--grid",
        nargs="+",
        default=None,
        metavar="KEY:V1,V2",
        help="also sweep these YAML keys over their values, e.g. loss:mse,huber tau:0.005,0.01 (every "
        "combination; each point's runs are named by it in the report, e.g. MQF [loss=huber])",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT",
        help="join the Ray cluster of this head node (`ray start --head`; 'auto': the one on this "
        "machine); default: a local Ray of this machine's CPUs",
    )
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument(
        "--max-retries",
        type=int,
        default=DEFAULT_MAX_RETRIES,
        help=f"retries of a run whose worker died (default {DEFAULT_MAX_RETRIES})",
    )
    p.add_argument(
        "--save-freq", type=int, default=None, help="checkpoint every N env steps (default: a tenth of -n)"
    )
    p.set_defaults(func=sweep_command)


def _add_include_unfinished(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--include-unfinished",
        action="store_true",
        help="also count runs that did not reach their budget (interrupted, killed); their method gets a *",
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``sb3-mqf`` parser with its six subcommands."""
    parser = _Parser(prog="sb3-mqf", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(
        dest="command", metavar="{train,evaluate,plot,report,optimize,sweep}", parser_class=_Parser
    )
    sub.required = True
    common, runs = _shared()
    _add_train(sub, common, runs)
    add_evaluate_parser(sub)
    _add_plot(sub)
    _add_report(sub)
    _add_optimize(sub, common)
    _add_sweep(sub, common, runs)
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
    except OSError as exc:  # a read-only folder, a full disk, a path that is a folder: what and where
        where = f"{exc.filename}: " if exc.filename else ""
        print(
            f"sb3-mqf {args.command}: error: {where}{exc.strerror or exc} (files written so far are intact; "
            "free space or make the folder writable, then run the command again)",
            file=sys.stderr,
        )
        raise SystemExit(USAGE_ERROR) from None
