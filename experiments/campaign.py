"""The campaign runner: a study's cells as ``sb3-mqf sweep`` tasks, each finished cell collected.

A study (``experiments/studies/<study>.yml``) lists lines of cells: an env, a budget in env
steps, seeds ``0 .. seeds-1`` and arms. An arm is an algorithm with its YAML as it is
(``mqf``), or a named variant of one in the study's ``arms:`` (an algorithm, a label for plots
and reports, ``train --hyperparams`` entries). Each cell is one run trained as ``sb3-mqf train``
trains it, in ``<logs>/<scenario>/<arm>/``, with a greedy evaluation of 10 episodes every 5 000
env steps on the landmark scenarios and every 10 000 elsewhere, and a checkpoint every tenth of
the budget. In the same task the final model is then evaluated greedily on the test seed 1000:
over 1 000 episodes in 10 env copies; on the walker legs over 100 episodes in 100 copies, one
episode each (every episode of a multiwalker copy starts alike, docs/scenarios.md), and also as
the authors measured (``--protocol authors``: one start, 10 episodes, fresh candidates). A line
may change any of these (``eval_freq``, ``eval_episodes``, ``final_episodes``, ``final_n_envs``,
``authors_protocol``) and add ``hyperparams`` to all its arms.

As each cell finishes, its small files (config, evaluations, final evaluations, the monitor
gzipped) go to ``<out>/<scenario>/<arm>/seed<k>/``, committed at once with ``--commit``. A cell
found there is done; a stopped one is resumed from its checkpoint by running the same command
again. Within a line the seeds are interleaved across arms (seed 0 of each, then seed 1, ...),
so a campaign stopped early has balanced seeds; two cells run at a time (``--jobs``), one
thread each. ``list`` says what each cell left should take: the median training time of the
study's collected cells of the same arm, env and budget. ``run --deadline HH:MM`` starts a cell
only if that time (zero where none is known) still ends by then, so a campaign on a wall-clock
allocation leaves no cell half run; a cell to resume counts its whole time.

    python experiments/campaign.py list experiments/studies/reproduction.yml [--tier 1 2] [--only ENV_ID]
    nice -n 5 python experiments/campaign.py run experiments/studies/authors_settings.yml --commit
    python experiments/campaign.py run experiments/studies/ablation.yml --tier arms --deadline 19:30
    python experiments/campaign.py run experiments/studies/ablation.yml --arms s01 s02 --seeds 0

Then ``sb3-mqf report -f <out> --paper --per-seed`` and ``sb3-mqf plot -f <out>``.
"""

from __future__ import annotations

import argparse
import contextlib
import gzip
import io
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import yaml
from filelock import FileLock

from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.build import check_buildable, prepare
from sb3_mqf.zoo.cli import main as sb3_mqf
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.ray_tasks import connect, import_ray, run_tasks, user_modules
from sb3_mqf.zoo.run_folder import RunFolder, env_folder_name
from sb3_mqf.zoo.sweep import cell_jobs, run_cell

TEST_SEED = 1000
#: The protocol by scenario family (the env id's first part); others get ``PROTOCOL`` as it is.
PROTOCOL = {
    "eval_freq": 10_000,
    "eval_episodes": 10,
    "final_episodes": 1000,
    "final_n_envs": 10,
    "authors_protocol": False,
}
FAMILY_PROTOCOL = {
    "LandmarkCapture": {"eval_freq": 5000},
    "MultiWalkerLegs": {"final_episodes": 100, "final_n_envs": 100, "authors_protocol": True},
}
LINE_KEYS = {"tier", "env", "budget", "seeds", "arms", "hyperparams", *PROTOCOL}
ARM_KEYS = {"algo", "label", "hyperparams"}


@dataclass(frozen=True)
class Arm:
    """What a cell trains: an algorithm, its name in plots and reports, its overrides."""

    name: str
    algo: str
    label: str | None = None
    hyperparams: tuple[str, ...] = ()


@dataclass(frozen=True)
class Cell:
    """One arm on one env with one seed, and how it is run and measured."""

    tier: str
    env: str
    budget: int
    arm: Arm
    seed: int
    protocol: tuple[tuple[str, Any], ...]
    hyperparams: tuple[str, ...] = ()

    @property
    def scenario(self) -> str:
        """``LandmarkCapture-2A2L-v0`` -> ``2a2l``; an env of another form, its folder name."""
        match = re.fullmatch(r"[A-Za-z]+-([A-Za-z0-9]+)-v\d+", self.env)
        return match.group(1).lower() if match else env_folder_name(self.env)

    def __str__(self) -> str:
        return f"{self.arm.name} on {self.env}, seed {self.seed}, {self.budget} env steps"


@dataclass(frozen=True)
class Study:
    """A study file: where its runs and collected cells go, and its cells in order."""

    path: Path
    out: Path
    logs: Path
    cells: tuple[Cell, ...]
    #: the named variants, in the file's order
    arms: dict[str, Arm]

    def dest(self, cell: Cell) -> Path:
        return self.out / cell.scenario / cell.arm.name / f"seed{cell.seed}"

    def log_folder(self, cell: Cell) -> Path:
        return self.logs / cell.scenario / cell.arm.name

    def left(self, cells: Sequence[Cell]) -> list[Cell]:
        """The cells not collected yet."""
        return [cell for cell in cells if not (self.dest(cell) / "final_evaluation.json").is_file()]

    def expected_seconds(self, cell: Cell) -> tuple[float, int] | None:
        """The median ``training_seconds`` of the collected cells of ``cell``'s arm, env and budget
        (any seed), and how many there are; ``None`` before the first."""
        times = []
        for other in self.cells:
            if (other.arm, other.env, other.budget) != (cell.arm, cell.env, cell.budget):
                continue
            try:
                config = yaml.safe_load((self.dest(other) / "config.yml").read_text())
            except (OSError, yaml.YAMLError):
                continue
            seconds = config.get("training_seconds") if isinstance(config, dict) else None
            if isinstance(seconds, (int, float)) and (self.dest(other) / "final_evaluation.json").is_file():
                times.append(float(seconds))
        return (statistics.median(times), len(times)) if times else None


def describe(study: Study, cell: Cell) -> str:
    """A cell and, once one of its arm is collected, the training time to expect."""
    expected = study.expected_seconds(cell)
    if expected is None:
        return str(cell)
    seconds, n = expected
    return f"{cell}: about {seconds / 60:.0f} min of training (median of {n} collected)"


def parse_deadline(text: str, now: datetime | None = None) -> float:
    """``HH:MM`` (its next occurrence, local time) or an ISO date and time, as a POSIX timestamp.

    :raises ZooError: another form, or a date and time already past
    """
    now = now or datetime.now()
    try:
        if re.fullmatch(r"\d{1,2}:\d{2}", text):
            hour, minute = map(int, text.split(":"))
            moment = now.replace(hour=hour, minute=minute, second=0, microsecond=0)
            if moment <= now:
                moment += timedelta(days=1)
        else:
            moment = datetime.fromisoformat(text)
            if moment.tzinfo is not None:  # a time with its UTC offset: the same moment on this clock
                moment = moment.astimezone().replace(tzinfo=None)
    except ValueError:
        moment = None
    if moment is None:
        raise ZooError(f"--deadline {text}: expected HH:MM or an ISO date and time (2026-12-18T19:30)")
    if moment <= now:
        raise ZooError(f"--deadline {text}: already past; name a later time")
    return moment.timestamp()


def _fail(path: Path, where: str, what: str) -> ZooError:
    return ZooError(f"{path}: {where}: {what}")


def _tokens(path: Path, where: str, value: Any) -> tuple[str, ...]:
    """A ``hyperparams`` entry: a list of ``KEY:VALUE`` strings."""
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(v, str) and ":" in v for v in value):
        raise _fail(path, where, f"hyperparams must be a list of KEY:VALUE strings, got {value!r}")
    return tuple(value)


def load_study(path: str | Path) -> Study:
    """Read and check a study file; every problem is one line naming the file and the entry.

    :raises ZooError: a missing or malformed file, key or value
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ZooError(f"{path}: cannot read the study ({' '.join(str(exc).split())[:200]})") from None
    if not isinstance(data, dict) or not isinstance(data.get("lines"), list) or not data["lines"]:
        raise _fail(path, "top level", "expected a mapping with out, logs and a non-empty list of lines")
    for key in ("out", "logs"):
        if not isinstance(data.get(key), str):
            raise _fail(path, key, "expected a folder, relative to the project root")
    unknown = set(data) - {"out", "logs", "lines", "arms"}
    if unknown:
        raise _fail(path, "top level", f"unknown keys {sorted(unknown)}; expected out, logs, arms, lines")
    if not isinstance(data.get("arms") or {}, dict):
        raise _fail(path, "arms", "expected a mapping of arm names to {algo, label, hyperparams}")
    arms: dict[str, Arm] = {}
    for name, spec in (data.get("arms") or {}).items():
        if not isinstance(spec, dict) or not isinstance(spec.get("algo"), str) or set(spec) - ARM_KEYS:
            raise _fail(path, f"arms: {name}", f"expected a mapping of {sorted(ARM_KEYS)} with an algo")
        if spec["algo"] not in ALGOS:
            raise _fail(path, f"arms: {name}", f"algo {spec['algo']!r} is not one of {', '.join(ALGOS)}")
        hyperparams = _tokens(path, f"arms: {name}", spec.get("hyperparams"))
        arms[str(name)] = Arm(str(name), spec["algo"], spec.get("label"), hyperparams)
    cells = []
    for i, line in enumerate(data["lines"], 1):
        where = f"line {i}"
        if not isinstance(line, dict) or set(line) - LINE_KEYS:
            raise _fail(path, where, f"expected a mapping of {sorted(LINE_KEYS)}, got {line!r}")
        env, budget, seeds, names = line.get("env"), line.get("budget"), line.get("seeds"), line.get("arms")
        if not isinstance(env, str) or type(budget) is not int or budget <= 0:
            raise _fail(path, where, "needs env (an env id) and budget (env steps > 0)")
        if type(seeds) is not int or seeds <= 0:
            raise _fail(path, where, f"seeds must be a count > 0 (seeds 0 .. seeds-1), got {seeds!r}")
        if not isinstance(names, list) or not names:
            raise _fail(path, where, "arms must be a non-empty list of arm or algorithm names")
        unknown_arms = [str(name) for name in names if name not in arms and name not in ALGOS]
        if unknown_arms:
            raise _fail(
                path, where, f"{', '.join(unknown_arms)}: neither an arm of the study nor an algorithm"
            )
        protocol = {**PROTOCOL, **FAMILY_PROTOCOL.get(env.split("-", 1)[0], {})}
        protocol.update({key: line[key] for key in PROTOCOL if key in line})
        for key, value in protocol.items():
            flag = key == "authors_protocol"
            if type(value) is not (bool if flag else int) or (not flag and key != "eval_freq" and value <= 0):
                wanted = "true or false" if flag else "a whole number > 0"
                raise _fail(path, where, f"{key} must be {wanted}, got {value!r}")
        hyperparams = _tokens(path, where, line.get("hyperparams"))
        if len(set(map(str, names))) < len(names):
            raise _fail(path, where, f"arms lists an arm twice: {names}")
        for seed in range(seeds):
            for name in names:
                arm = arms.get(name, Arm(name, name))
                if any((c.env, c.arm.name, c.seed) == (env, name, seed) for c in cells):
                    raise _fail(path, where, f"{name} on {env}, seed {seed} is a cell of an earlier line too")
                cells.append(
                    Cell(
                        str(line.get("tier", "")),
                        env,
                        budget,
                        arm,
                        seed,
                        tuple(protocol.items()),
                        hyperparams,
                    )
                )
    root = project_root(path)
    return Study(path, root / data["out"], root / data["logs"], tuple(cells), arms)


def project_root(path: Path) -> Path:
    """The repository of a study file (the nearest folder above it holding ``.git``; its own folder
    outside one): ``out`` and ``logs`` are relative to it, wherever the command runs."""
    folder = path.resolve().parent
    return next((f for f in (folder, *folder.parents) if (f / ".git").exists()), folder)


def select(
    study: Study,
    tiers: Sequence[str] | None = None,
    only: str | None = None,
    arms: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
) -> list[Cell]:
    """The study's cells of these tiers, env, arms and seeds (all of each when not given).

    :raises ZooError: a tier, env, arm or seed the study does not have
    """
    for given, known, what in (
        (tiers, {c.tier for c in study.cells}, "tier"),
        ([only] if only else None, {c.env for c in study.cells}, "env"),
        (arms, {c.arm.name for c in study.cells}, "arm"),
        (seeds, {c.seed for c in study.cells}, "seed"),
    ):
        missing = sorted(map(str, set(given or ()) - known))
        if missing:
            raise ZooError(
                f"{study.path}: no {what} {', '.join(missing)} (it has {', '.join(sorted(map(str, known)))})"
            )
    return [
        cell
        for cell in study.cells
        if (not tiers or cell.tier in tiers)
        and (only is None or cell.env == only)
        and (not arms or cell.arm.name in arms)
        and (seeds is None or cell.seed in seeds)
    ]


def train_and_evaluate(
    run_dir: str, job: Any | None, protocol: dict[str, Any], start_by: float | None = None
) -> dict[str, Any]:
    """The Ray task of a cell: train (or resume) the run unless ``job`` is ``None`` (trained
    already), then its final evaluations. Training does not start after ``start_by`` (a POSIX
    time), so that it can end by the campaign's deadline."""
    if job is not None and start_by is not None and time.time() > start_by:
        return {"code": 0, "status": "not started", "message": "it would not end by the deadline"}
    result = run_cell(job) if job is not None else {"code": 0, "status": "complete"}
    if result["code"] != 0 or result["status"] != "complete":
        return result
    run = Path(run_dir)
    finals = [
        (
            "final_evaluation.json",
            ["-n", str(protocol["final_episodes"]), "--n-envs", str(protocol["final_n_envs"])],
        )
    ]
    if protocol["authors_protocol"]:
        finals.append(("final_evaluation_authors.json", ["--protocol", "authors", "-n", "10"]))
    for name, options in finals:
        if _measured_as(run / name, options):
            continue
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = sb3_mqf(["evaluate", str(run), *options, "--seed", str(TEST_SEED)])
        if code != 0:
            return {**result, "code": code, "message": f"evaluate: {err.getvalue().strip()[-300:]}"}
    return result


def _measured_as(path: Path, options: list[str]) -> bool:
    """Whether ``path`` is a final evaluation of the final model by ``evaluate <options> --seed 1000``
    (not one of a checkpoint, or with other episodes, copies or seed, that an earlier evaluate left)."""
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    given = dict(zip(options[::2], options[1::2], strict=True))
    return (
        record.get("checkpoint") is False
        and record.get("seed") == TEST_SEED
        and record.get("n_episodes") == int(given["-n"])
        and record.get("n_envs", 1) == int(given.get("--n-envs", 1))
        and (record.get("protocol") == "authors") == (given.get("--protocol") == "authors")
    )


def collect(run: Path, dest: Path) -> float:
    """Copy the run's small files to ``dest`` (the monitor gzipped, reproducibly); its final team reward."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("config.yml", "evaluations.csv", "evaluations.npz", "final_evaluation_authors.json"):
        if (run / name).is_file():
            shutil.copyfile(run / name, dest / name)
    for monitor in sorted(run.glob("*monitor.csv")):
        (dest / f"{monitor.name}.gz").write_bytes(gzip.compress(monitor.read_bytes(), 9, mtime=0))
    # Last, and whole or not at all: its presence marks the cell collected.
    partial = dest / "final_evaluation.json.partial"
    shutil.copyfile(run / "final_evaluation.json", partial)
    os.replace(partial, dest / "final_evaluation.json")
    final = json.loads((dest / "final_evaluation.json").read_text())
    return round(float(final["metrics"]["reward"]["mean"]), 2)


def commit(dest: Path, message: str) -> None:
    """Commit ``dest`` alone, if it holds anything uncommitted; other commits of this checkout wait
    on the same lock, and it on theirs. A failure is one line on stderr: the cell stays collected
    and the next ``run --commit`` commits it."""
    git = ["git", "-C", str(dest)]
    try:
        git_dir = subprocess.run(
            [*git, "rev-parse", "--absolute-git-dir"], capture_output=True, text=True, check=True
        )
        with FileLock(Path(git_dir.stdout.strip()) / "reproduction.lock"):
            status = subprocess.run(
                [*git, "status", "--porcelain", "--", "."], capture_output=True, text=True, check=True
            )
            if status.stdout.strip():
                subprocess.run([*git, "add", "--", "."], capture_output=True, text=True, check=True)
                subprocess.run(
                    [*git, "commit", "-q", "-m", message, "--", "."],
                    capture_output=True,
                    text=True,
                    check=True,
                )
    except subprocess.CalledProcessError as exc:
        reason = " ".join((exc.stderr or exc.stdout or "").split())[:300] or f"exit {exc.returncode}"
        print(
            f"campaign: git could not commit {os.path.relpath(dest)} ({reason}); run again with --commit, or commit it yourself",
            file=sys.stderr,
        )


def run_study(
    study: Study,
    cells: Sequence[Cell],
    jobs: int,
    do_commit: bool,
    command: str,
    deadline: float | None = None,
) -> int:
    """Train, evaluate and collect ``cells`` (those not collected yet); 0 when all are collected.
    With a ``deadline`` (a POSIX time) a cell's training starts only if its expected time
    (:meth:`Study.expected_seconds`) ends by then."""
    todo = study.left(cells)
    if do_commit:  # collected by an earlier run whose commit did not happen (interrupted, git failed)
        for cell in cells:
            if cell not in todo:
                commit(study.dest(cell), f"Campaign {study.path.stem}: {cell}")
    if not todo:
        print(f"campaign: all {len(cells)} cells collected in {study.out}")
        return 0
    calls, cell_of, prepared = {}, {}, {}
    for cell in todo:  # every arm is checked, once for all its seeds, before any folder is created
        key = (cell.arm, cell.env, cell.budget, cell.hyperparams)
        if key not in prepared:
            overrides = [*cell.hyperparams, *cell.arm.hyperparams] or None
            hyperparams, conf = prepare(cell.arm.algo, cell.env, overrides, None, cell.budget, None)
            check_buildable(cell.arm.algo, cell.env, hyperparams, "cpu")
            prepared[key] = hyperparams, conf
        cell_of[cell] = prepared[key]
    kept: list[str] = []  # failed for good: status failed, why in config.yml and traceback.txt
    for cell, (hyperparams, conf) in cell_of.items():
        protocol = dict(cell.protocol)
        new, done = cell_jobs(
            cell.arm.algo,
            cell.env,
            [cell.seed],
            hyperparams,
            conf,
            log_folder=study.log_folder(cell),
            eval_freq=protocol["eval_freq"],
            eval_episodes=protocol["eval_episodes"],
            save_freq=None,
            device="cpu",
            command=command,
            label=cell.arm.label,
        )
        start_by = None
        if deadline is not None:
            start_by = deadline - (study.expected_seconds(cell) or (0.0, 0))[0]
        for _, job in new:
            calls[cell] = (job.run_dir, job, protocol, start_by)
        for _, run_dir in done:  # trained already: a failed run is kept as the record, not run again
            if RunFolder(run_dir).load_config().get("status") == "failed":
                kept.append(str(run_dir))
                print(f"failed: {cell}: {run_dir}: status failed (kept, not run again)", flush=True)
            else:
                calls[cell] = (str(run_dir), None, protocol)
    unfinished: list[str] = []
    if calls:
        code = _run_calls(study, calls, jobs, do_commit, unfinished, kept, len(cells) - len(todo), len(cells))
        if code:
            return code
    if unfinished or kept:
        print(
            f"campaign: {len(unfinished) + len(kept)} of {len(todo)} cells did not finish"
            + (f"; run the same command again to resume {', '.join(unfinished)}" if unfinished else "")
            + (
                f"; {', '.join(kept)} failed (the error in config.yml's failed_by, the traceback in "
                "traceback.txt): fix the cause and move the folder away to run it anew"
                if kept
                else ""
            ),
            file=sys.stderr,
        )
        return 1
    print(f"campaign: all {len(cells)} cells collected in {study.out}")
    return 0


def _warn_autogroup(flag: Path = Path("/proc/sys/kernel/sched_autogroup_enabled")) -> None:
    """Say so when nice cannot order this campaign's cells against other sessions' work."""
    try:
        enabled = flag.read_text().strip() == "1"
    except OSError:
        return
    if enabled:
        print(
            "campaign: autogroup scheduling is on, so every session gets an equal share of the cores "
            "whatever its nice value, and work of another session takes half of them from the cells; "
            "`sysctl kernel.sched_autogroup_enabled=0` (as root) turns it off",
            file=sys.stderr,
        )


def _run_calls(
    study: Study,
    calls: dict[Cell, tuple[Any, ...]],
    jobs: int,
    do_commit: bool,
    unfinished: list[str],
    kept: list[str],
    collected: int,
    total: int,
) -> int:
    """Run the cells' tasks, collecting (and committing) each as it finishes; a run that did not
    finish goes to ``unfinished``, or to ``kept`` when it failed for good. 0, or 130 when interrupted."""
    ray = import_ray("the campaign")
    _warn_autogroup()
    if __name__ != "__main__":  # imported (tests, ablation_screen): workers cannot import this file
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    print(f"campaign: {collected} of {total} cells collected, {len(calls)} to run, {jobs} at a time")
    started = connect(ray, None, jobs, user_modules([cell.env for cell in calls]), "campaign")
    try:
        for cell, result in run_tasks(ray, train_and_evaluate, calls, max_retries=3):
            run_dir = calls[cell][0]
            if result["status"] == "not started":
                unfinished.append(str(run_dir))
                print(f"not started: {cell}: {result['message']}", flush=True)
                continue
            if result["code"] != 0 or result["status"] != "complete":
                (kept if result["status"] == "failed" else unfinished).append(str(run_dir))
                print(
                    f"failed: {cell}: {run_dir}: {result.get('message') or result.get('status')}", flush=True
                )
                continue
            dest = study.dest(cell)
            reward = collect(Path(run_dir), dest)
            print(f"done: {cell}: final team reward {reward} -> {os.path.relpath(dest)}", flush=True)
            if do_commit:
                commit(dest, f"Campaign {study.path.stem}: {cell} (final team reward {reward})")
    except KeyboardInterrupt:
        print("\ncampaign interrupted: run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        if started:
            ray.shutdown()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="campaign", description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=["run", "list"], help="run the cells left, or list them")
    parser.add_argument("study", help="a study file, e.g. experiments/studies/reproduction.yml")
    parser.add_argument("--tier", nargs="+", default=None, help="only the lines of these tiers")
    parser.add_argument("--only", default=None, metavar="ENV_ID", help="only the lines of this env")
    parser.add_argument("--arms", nargs="+", default=None, help="only these arms")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="only these seeds")
    parser.add_argument("--jobs", type=int, default=2, help="cells at a time, one CPU each (default 2)")
    parser.add_argument("--commit", action="store_true", help="commit each cell's folder as it is collected")
    parser.add_argument(
        "--deadline",
        default=None,
        metavar="HH:MM",
        help="start a cell only if its expected training time ends by then (HH:MM, or an ISO date and time)",
    )
    args = parser.parse_args(argv)
    try:
        if args.jobs < 1:
            raise ZooError(f"--jobs must be >= 1, got {args.jobs}")
        deadline = parse_deadline(args.deadline) if args.deadline is not None else None
        study = load_study(args.study)
        cells = select(study, args.tier, args.only, args.arms, args.seeds)
        if args.action == "list":
            for cell in study.left(cells):
                print(describe(study, cell))
            return 0
        command = "python experiments/campaign.py " + " ".join(sys.argv[1:] if argv is None else argv)
        return run_study(study, cells, args.jobs, args.commit, command, deadline)
    except ZooError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
