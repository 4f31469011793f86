"""``sb3-mqf sweep``: a grid of tiny runs as Ray tasks, on a local Ray and on a ``ray start --head`` node.

A worker is killed mid-run (SIGKILL of its own process, after its first
checkpoint): Ray retries the task, which takes over the dead worker's run lock
and resumes from the checkpoint. With ``--max-retries 0`` the run stays
unfinished, and launching the same sweep again resumes it; a third launch
repeats nothing.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from test_zoo import ENV, TINY

from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.locks import LOCK

ray = pytest.importorskip("ray")

BUDGET = 300
#: 2 algorithms x 2 seeds: 4 runs; checkpoints every 30 env steps (the default, a tenth of -n).
SWEEP = [
    "sweep",
    "--algos",
    "mqf",
    "iqf",
    "--envs",
    ENV,
    "--seeds",
    "0",
    "1",
    "-n",
    str(BUDGET),
    "--eval-freq",
    "150",
    "--eval-episodes",
    "2",
    "--hyperparams",
    *TINY,
]
RAY_BIN = Path(sys.executable).with_name("ray")


@pytest.fixture(scope="module", autouse=True)
def _ray_environment(ray_environment):
    """Every test of this module runs in the session's Ray environment (conftest.py)."""


@pytest.fixture
def short_tmp():
    """A short folder for Ray's sessions (its socket paths must stay under 108 characters)."""
    path = Path(tempfile.mkdtemp(prefix="sbr", dir="/tmp"))
    yield path
    shutil.rmtree(path, ignore_errors=True)


def _killer(log_folder: Path, marker: Path) -> BaseCallback:
    """A callback that kills its own worker process (SIGKILL) once in the whole sweep, after its
    run's first checkpoint, half way through; ``marker`` records which run it was.

    A class defined here, in a function, is pickled by value, so Ray workers need not import tests/.
    """

    class KillWorkerOnce(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls < BUDGET // 2 or marker.exists():
                return True
            mine = [
                lock.parent
                for lock in log_folder.rglob(LOCK)
                if lock.read_text().split()[:1] == [str(os.getpid())]
            ]
            if mine and (mine[0] / "checkpoint.zip").is_file():
                try:
                    fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                except FileExistsError:
                    return True
                os.write(fd, str(mine[0]).encode())
                os.close(fd)
                os.kill(os.getpid(), signal.SIGKILL)
            return True

    return KillWorkerOnce()


def _configs(log_folder: Path) -> dict[Path, dict]:
    return {p.parent: yaml.safe_load(p.read_text()) for p in sorted(log_folder.rglob("config.yml"))}


def _mtimes(log_folder: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in log_folder.rglob("*") if p.is_file()}


def _check_converged(log_folder: Path, killed: Path) -> None:
    configs = _configs(log_folder)
    assert len(configs) == 4
    assert {(c["algo"], c["seed"]) for c in configs.values()} == {
        (a, s) for a in ("mqf", "iqf") for s in (0, 1)
    }
    assert all(c["status"] == "complete" for c in configs.values())
    assert not list(log_folder.rglob(LOCK))  # the dead worker's lock was taken over and released
    # Only the killed run was resumed, from a checkpoint before its end.
    resumed = {run: c["resumed"] for run, c in configs.items() if "resumed" in c}
    assert list(resumed) == [killed]
    assert 0 < resumed[killed][-1]["from_env_steps"] < BUDGET
    assert resumed[killed][-1]["from_env_steps"] % (BUDGET // 10) == 0


def _rerun_repeats_nothing(log_folder: Path, extra: list[str], capsys) -> None:
    before = _mtimes(log_folder)
    assert main([*SWEEP, "-f", str(log_folder), *extra]) == 0
    out = capsys.readouterr().out
    assert "all 4 runs complete, nothing to do" in out and out.count("complete: ") == 4
    assert "Final greedy evaluation" in out and "(n=2)" in out  # the report over the sweep's runs
    assert _mtimes(log_folder) == before


def test_unreachable_address_is_one_line(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nothing listens there
    with pytest.raises(SystemExit) as exc:
        main([*SWEEP, "-f", str(tmp_path / "logs"), "--address", f"127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.count("\n") == 1 and err.startswith(f"sb3-mqf sweep: error: --address 127.0.0.1:{port}: ")
    assert not ray.is_initialized()
    assert not (tmp_path / "logs").exists()  # no run folder queued for a cluster that is not there


def test_sweep_on_a_local_ray_resumes_an_unfinished_run_when_relaunched(tmp_path, local_ray, capsys):
    logs = tmp_path / "logs"
    marker = tmp_path / "killed"
    # No retries: the killed run stays unfinished and the sweep says so.
    code = main([*SWEEP, "-f", str(logs), "--max-retries", "0"], callbacks=[_killer(logs, marker)])
    out = capsys.readouterr()
    killed = Path(marker.read_text())
    assert code == 1
    assert out.out.count("done: ") == 3 and out.out.count("failed: ") == 1
    assert "failed: mqf" in out.out or "failed: iqf" in out.out
    assert str(killed) in out.out
    assert "1 of 4 runs did not finish" in out.err
    config = yaml.safe_load((killed / "config.yml").read_text())
    assert config["status"] == "running" and (killed / "checkpoint.zip").is_file()

    # The same sweep again: only that run, resumed from its checkpoint, in its own folder.
    assert main([*SWEEP, "-f", str(logs)]) == 0
    out = capsys.readouterr().out
    assert "sweep: 3 of 4 runs complete, 1 submitted" in out
    assert f"{killed}, {BUDGET} env steps" in out and "resumed from its checkpoint" in out
    _check_converged(logs, killed)

    _rerun_repeats_nothing(logs, [], capsys)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sweep_on_a_head_node_retries_a_dead_worker(tmp_path, short_tmp, capsys):
    assert RAY_BIN.is_file()
    port = _free_port()
    head = subprocess.Popen(
        [
            str(RAY_BIN),
            "start",
            "--head",
            "--node-ip-address",
            "127.0.0.1",
            "--port",
            str(port),
            "--num-cpus",
            "2",
            "--include-dashboard",
            "false",
            "--object-store-memory",
            str(80 * 2**20),
            "--temp-dir",
            str(short_tmp),
            "--disable-usage-stats",
            "--block",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=tmp_path,
        start_new_session=True,  # its own process group, stopped as one below
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert head.poll() is None and time.monotonic() < deadline, "the head node did not start"
                time.sleep(0.5)
        logs = tmp_path / "logs"
        marker = tmp_path / "killed"
        address = ["--address", f"127.0.0.1:{port}"]
        code = main([*SWEEP, "-f", str(logs), *address], callbacks=[_killer(logs, marker)])
        out = capsys.readouterr().out
        killed = Path(marker.read_text())
        assert code == 0, out
        assert out.count("done: ") == 4 and "failed: " not in out
        assert f"{killed}, {BUDGET} env steps" in out and "resumed from its checkpoint" in out
        _check_converged(logs, killed)
        assert not ray.is_initialized()  # the sweep disconnected

        _rerun_repeats_nothing(logs, address, capsys)
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait(15)


def _grid_cells(tmp_path, *extra):
    from sb3_mqf.zoo.cli import build_parser
    from sb3_mqf.zoo.sweep import _cell_jobs

    argv = ["sweep", "--algos", "mqf", "--envs", ENV, "--seeds", "0", "1", "-n", "300", "-f", str(tmp_path)]
    args = build_parser().parse_args([*argv, "--hyperparams", *TINY, *extra])
    return _cell_jobs(args, "sb3-mqf sweep")


def test_a_grid_sweeps_every_combination_each_named_by_its_point(tmp_path):
    todo, done = _grid_cells(tmp_path, "--grid", "loss:mse,huber", "tau:0.005,0.01")
    assert not done and len(todo) == 8  # 2 x 2 points x 2 seeds, each its own queued folder
    assert len({job.run_dir for _, job in todo}) == 8
    points = {(job.hyperparams["loss"], job.hyperparams["tau"], job.label) for _, job in todo}
    assert ("huber", 0.01, "MQF [loss=huber, tau=0.01]") in points and len(points) == 4
    assert str(todo[0][0]) == f"mqf on {ENV}, seed 0, loss=mse, tau=0.005"
    again, _ = _grid_cells(tmp_path, "--grid", "loss:mse,huber", "tau:0.005,0.01")
    assert [job.run_dir for _, job in again] == [job.run_dir for _, job in todo]  # found again by config


def test_a_grid_value_may_hold_commas_and_env_kwargs_reach_every_env(tmp_path):
    from sb3_mqf.zoo.sweep import grid_points

    wide = "policy_kwargs:dict(net_arch=[8],n_action_samples=10),dict(net_arch=[8, 8],n_action_samples=10)"
    assert [v for ((_, v),) in grid_points([wide])] == [
        "dict(net_arch=[8],n_action_samples=10)",
        "dict(net_arch=[8, 8],n_action_samples=10)",
    ]
    todo, _ = _grid_cells(tmp_path, "--env-kwargs", "max_cycles:30")
    assert all(job.hyperparams["env_kwargs"]["max_cycles"] == 30 and job.label is None for _, job in todo)


@pytest.mark.parametrize(
    ("grid", "fragment"),
    [
        (["loss"], "malformed --grid entry 'loss'"),
        (["loss:mse,"], "malformed --grid entry"),
        (["loss:mse", "loss:huber"], "--grid loss: the key is given in --grid too"),
        (["learning_starts:10,20"], "--grid learning_starts: the key is given in --hyperparams too"),
    ],
)
def test_a_malformed_grid_is_one_line_before_ray_starts(tmp_path, capsys, grid, fragment):
    from test_faults import _fails

    argv = ["sweep", "--algos", "mqf", "--envs", ENV, "--seeds", "0", "-f", str(tmp_path)]
    _fails([*argv, "--hyperparams", *TINY, "--grid", *grid], capsys, fragment)
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_an_env_module_of_the_users_reaches_workers_that_cannot_import_it(tmp_path, capsys):
    """The module lives in a folder only the driver has on its path: without Ray's ``py_modules``
    the workers would fail with ModuleNotFoundError."""
    from sb3_mqf.zoo.ray_tasks import user_modules

    source = tmp_path / "src"
    source.mkdir()
    (source / "my_spread.py").write_text(
        "from mpe2 import simple_spread_v3\n\n\n"
        "def parallel_env(**kwargs):\n"
        "    return simple_spread_v3.parallel_env(continuous_actions=True, max_cycles=10, **kwargs)\n"
    )
    env = "my_spread:parallel_env"
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(source))
        assert user_modules([env, ENV, "mpe2.simple_spread_v3:parallel_env"]) == [
            str(source / "my_spread.py")
        ]
        argv = [
            "sweep",
            "--algos",
            "iqf",
            "--envs",
            env,
            "--seeds",
            "0",
            "-n",
            "60",
            "-f",
            str(tmp_path / "logs"),
        ]
        hyperparams = [
            "learning_starts:20",
            "batch_size:8",
            "policy_kwargs:dict(net_arch=[8],n_action_samples=8)",
        ]
        options = ["--num-cpus", "1", "--eval-freq", "30", "--eval-episodes", "1"]  # the sweep starts its Ray
        assert main([*argv, *options, "--hyperparams", *hyperparams]) == 0
    out = capsys.readouterr().out
    assert f"done: iqf on {env}, seed 0" in out and "Final greedy evaluation" in out


def test_a_run_whose_env_raises_is_named_with_its_message_and_kept_as_failed(tmp_path, capsys):
    """An env of the user's that raises at step 40 of a 60-step run, through a sweep's own local Ray:
    the task's line names algo, env, seed and the exception's message; the run folder keeps
    ``status: failed``, the message and the traceback; the summary does not advise a rerun, and a
    relaunch keeps the record without training it again."""
    source = tmp_path / "src"
    source.mkdir()
    (source / "crash_spread.py").write_text(
        "from mpe2 import simple_spread_v3\n"
        "from pettingzoo.utils.wrappers import BaseParallelWrapper\n\n\n"
        "class CrashAt(BaseParallelWrapper):\n"
        "    def __init__(self, env, at):\n"
        "        super().__init__(env)\n"
        "        self.at, self.steps = at, 0\n\n"
        "    def step(self, actions):\n"
        "        self.steps += 1\n"
        "        if self.steps == self.at:\n"
        "            raise ValueError(f'the simulator diverged at step {self.steps}')\n"
        "        return super().step(actions)\n\n\n"
        "def parallel_env():\n"
        "    return CrashAt(simple_spread_v3.parallel_env(N=2, continuous_actions=True, max_cycles=10), 40)\n"
    )
    env, logs = "crash_spread:parallel_env", tmp_path / "logs"
    argv = ["sweep", "--algos", "iqf", "--envs", env, "--seeds", "0", "-n", "60", "-f", str(logs)]
    options = ["--num-cpus", "1", "--eval-freq", "0", "--eval-episodes", "1"]
    hyperparams = [
        "learning_starts:20",
        "batch_size:8",
        "policy_kwargs:dict(net_arch=[8],n_action_samples=8)",
    ]
    message = "ValueError: the simulator diverged at step 40"
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(source))
        assert main([*argv, *options, "--hyperparams", *hyperparams]) == 1
        captured = capsys.readouterr()
        (run,) = (logs / "iqf").iterdir()
        assert f"failed: iqf on {env}, seed 0: {run}: " in captured.out and message in captured.out
        assert "run the same command again" not in captured.err
        assert f"{run} failed (status failed" in captured.err
        config = yaml.safe_load((run / "config.yml").read_text())
        assert config["status"] == "failed" and config["failed_by"] == message
        assert "diverged" in (run / "traceback.txt").read_text()
        before = _mtimes(logs)
        assert main([*argv, *options, "--hyperparams", *hyperparams]) == 1
        out = capsys.readouterr().out
        assert f"failed: iqf on {env}, seed 0: {run}: {message} (kept, not run again)" in out
        assert _mtimes(logs) == before
