"""Faults and bad input of the pipeline: kills, damaged files, concurrent runs, values that cannot run.

Every failure is a CLI call that must end in exit status 2 with one line on
stderr naming the file or value (and what to do), and must leave nothing
behind where nothing should be written.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from test_zoo import ENV, ROOT
from test_zoo import TINY as ZOO_TINY
from test_zoo import TRAIN as ZOO_TRAIN

from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.replay_buffer import load_replay_buffer, save_replay_buffer, storage_arrays

#: test_zoo's tiny MQF, with the YAML's buffer_size (500 000 env steps: 500 000 rows of 2 agents).
TINY = [*ZOO_TINY, "buffer_size:500000"]
TRAIN = [*ZOO_TRAIN, "--eval-freq", "50", "--eval-episodes", "1"]
RUN = Path("logs/mqf") / f"{ENV}_1"


def _fails(argv: list[str], capsys: pytest.CaptureFixture[str], *fragments: str) -> str:
    """Run the CLI; assert exit status 2 and one line on stderr holding every fragment."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    return err


def _buffer_state(model) -> dict:
    rb = model.replay_buffer
    return {"pos": rb.pos, "full": rb.full, **{k: a.copy() for k, a in storage_arrays(rb).items()}}


def _same_buffer(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


class _InterruptAt(BaseCallback):
    """Ctrl-C once SB3 has counted ``at`` timesteps, keeping a copy of the replay buffer it saves."""

    def __init__(self, at: int):
        super().__init__()
        self.at = at
        self.buffer: dict = {}

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            self.buffer = _buffer_state(self.model)
            raise KeyboardInterrupt
        return True


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A run of 150 env steps stopped by Ctrl-C at 100, checkpoints at 50 (previous) and 100 (latest)."""
    logs = tmp_path_factory.mktemp("interrupted") / "logs"
    stop = _InterruptAt(200)  # SB3 timesteps: 100 env steps of 2 agents
    argv = [*TRAIN, "-n", "150", "--save-freq", "50", "--seed", "3", "-f", str(logs), "--hyperparams", *TINY]
    assert main(argv, callbacks=[stop]) == 130
    return logs / "mqf" / f"{ENV}_1", stop.buffer


@pytest.fixture
def run(interrupted, tmp_path, monkeypatch):
    """A copy of the interrupted run at ``logs/mqf/<env>_1`` in a fresh working folder."""
    monkeypatch.chdir(tmp_path)
    shutil.copytree(interrupted[0], RUN)
    return RUN


def _config(run_dir: Path) -> dict:
    return yaml.safe_load((run_dir / "config.yml").read_text())


def _monitor(run_dir: Path) -> list[dict[str, float]]:
    lines = (run_dir / "0.monitor.csv").read_text().splitlines()
    columns = lines[1].split(",")
    return [dict(zip(columns, map(float, line.split(",")), strict=True)) for line in lines[2:]]


def _evaluated(run_dir: Path) -> list[int]:
    with np.load(run_dir / "evaluations.npz") as data:
        return data["timesteps"].tolist()


# -- 1. unfinished runs --------------------------------------------------------------


def test_unfinished_runs_are_left_out_of_report_and_plot(run, capsys):
    assert _config(run)["status"] == "interrupted" and not (run / "train.lock").exists()
    done = run.with_name(f"{ENV}_2")
    shutil.copytree(run, done)
    config = _config(done)
    config["seed"] = 4  # another seed's run: report counts a seed once
    (done / "config.yml").write_text(yaml.safe_dump(config))
    assert main(["train", "--resume", str(done), "--verbose", "0"]) == 0
    assert _config(done)["status"] == "complete" and _evaluated(done) == [50, 100, 150]
    # Training time adds up over the interrupted session and the resumed one.
    before, after = _config(run)["training_seconds"], _config(done)["training_seconds"]
    assert 0 < before < after and _config(done)["machine"]["cpus"] >= 1
    capsys.readouterr()

    assert main(["report"]) == 0
    out, err = capsys.readouterr()
    assert err.strip() == (
        f"sb3-mqf report: leaving out 1 unfinished run (--include-unfinished keeps it): {run} (interrupted)"
    )
    assert "| MQF | " in out and "(n=1)" in out and "(n=2)" not in out
    assert main(["report", "--include-unfinished"]) == 0
    out, err = capsys.readouterr()
    assert "| MQF* | " in out and "(n=2)" in out and "including 1 unfinished run" in err
    assert main(["plot", "--env", ENV, "-o", "p.png"]) == 0
    assert "wrote p.png (1 runs)" in capsys.readouterr().out
    assert main(["plot", "--env", ENV, "-o", "p.png", "--include-unfinished"]) == 0
    assert "(2 runs)" in capsys.readouterr().out

    # Runs written before the status field: complete when the last evaluation reached the budget.
    for path in (run, done):
        config = _config(path)
        del config["status"]
        (path / "config.yml").write_text(yaml.safe_dump(config))
    assert main(["report"]) == 0
    out, err = capsys.readouterr()
    assert "(n=1)" in out and f"{run} (no completion mark, evaluated up to 100 of 150 env steps)" in err
    assert str(done) not in err


def test_committed_results_count_as_complete(capsys):
    """The committed study predates the status field; every run of it reached its budget."""
    assert main(["report", "-f", str(ROOT / "results/reduced_budget"), "--paper"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out == (ROOT / "results/reduced_budget/report.md").read_text()


# -- 2. damaged files ------------------------------------------------------------------


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _scramble(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 3 : len(data) // 3 + 64] = b"\xff" * 64
    path.write_bytes(bytes(data))


def test_truncated_model_is_one_line(run, capsys):
    _truncate(run / f"{ENV}.zip")
    _fails(
        ["evaluate", str(run), "-n", "1"], capsys, f"{run / ENV}.zip is damaged", "evaluate its checkpoint"
    )
    assert not (run / "final_evaluation.json").exists()


def test_damaged_checkpoint_falls_back_to_the_previous_one(run, capsys):
    _scramble(run / "checkpoint.zip")
    assert main(["train", "--resume", str(run), "--verbose", "0"]) == 0
    err = capsys.readouterr().err
    assert "damaged checkpoint.zip" in err and "resuming from the previous checkpoint" in err
    assert (run / "checkpoint.damaged.zip").is_file() and not (run / "train.lock").exists()
    config = _config(run)
    assert config["resumed"][0]["from_env_steps"] == 50 and config["status"] == "complete"
    assert _evaluated(run) == [50, 100, 150]
    assert [row["timesteps"] for row in _monitor(run)] == [50, 100, 150]  # rows of 50..100 redone once


@pytest.mark.parametrize(
    ("damage", "fragments"),
    [
        ("checkpoint.zip", ["checkpoint.zip is damaged", "no earlier checkpoint to fall back on"]),
        ("replay_buffer.npz", ["replay_buffer.npz is damaged", "delete it to resume with an empty replay"]),
        ("replay_buffer.pkl", ["replay_buffer.pkl is damaged", "delete it to resume with an empty replay"]),
    ],
)
def test_damaged_checkpoint_without_a_previous_one_is_one_line(run, capsys, damage, fragments):
    for name in ("checkpoint.prev.zip", "replay_buffer.prev.npz"):
        (run / name).unlink()
    if damage == "replay_buffer.pkl":  # a run written before replay_buffer.npz: SB3's pickle
        (run / "replay_buffer.npz").unlink()
        (run / damage).write_bytes(b"\x80\x04\x95\x00\x01\x00\x00")
    else:
        _truncate(run / damage)
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    _fails(["train", "--resume", str(run)], capsys, *fragments)
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before  # no config rewrite, no lock left


@pytest.mark.parametrize(
    ("folder", "fragment"),
    [("afile", "afile is a file, not a folder"), ("/proc/no/logs", "cannot create")],
)
def test_log_folder_that_cannot_hold_runs_is_one_line(folder, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    Path("afile").write_text("x")
    _fails([*TRAIN, "-n", "100", "-f", folder, "--hyperparams", *TINY], capsys, fragment)
    assert sorted(os.listdir()) == ["afile"] and Path("afile").read_text() == "x"


# -- 3. resume with a bad budget ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("budget", "fragment"),
    [("-5", "-n/--n-timesteps must be positive, got -5"), ("60", "-n 60 is below the 100 env steps")],
)
def test_resume_with_a_bad_budget_writes_nothing(run, capsys, budget, fragment):
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    _fails(["train", "--resume", str(run), "-n", budget], capsys, fragment)
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


# -- 4. one process per run ------------------------------------------------------------------


class _ResumeAgain(BaseCallback):
    """While this run trains, start a second ``--resume`` of it (and keep its exit status)."""

    def __init__(self, run_dir: Path):
        super().__init__()
        self.run_dir = run_dir
        self.code: object = None

    def _on_step(self) -> bool:
        if self.code is None:
            try:
                main(["train", "--resume", str(self.run_dir), "--verbose", "0"])
                self.code = 0
            except SystemExit as exc:
                self.code = exc.code
        return True


def test_second_resume_of_a_training_run_is_refused(run, capsys):
    second = _ResumeAgain(run)
    assert main(["train", "--resume", str(run), "--verbose", "0"], callbacks=[second]) == 0
    assert second.code == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"sb3-mqf train: error: {run} is in use: process {os.getpid()} is training it "
        f"(lock {run / 'train.lock'}); wait for it to end or stop it"
    )
    assert not (run / "train.lock").exists() and _config(run)["status"] == "complete"
    assert len(_monitor(run)) == 3  # one writer: 150 env steps, 3 episodes


# -- 5. SIGKILL --------------------------------------------------------------------------------

_KILLED = """
import os, signal, sys, torch
from stable_baselines3.common.callbacks import BaseCallback
from sb3_mqf.zoo.cli import main
torch.set_num_threads(1)

class Kill(BaseCallback):
    def _on_step(self):
        if self.num_timesteps >= 220:  # 110 env steps: after the episode that ends at 100
            os.kill(os.getpid(), signal.SIGKILL)
        return True

main(sys.argv[1:], callbacks=[Kill()])
"""


def test_sigkill_then_resume_trims_the_monitor_and_takes_over_the_lock(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    Path("killed.py").write_text(textwrap.dedent(_KILLED))
    argv = [*TRAIN, "-n", "150", "--save-freq", "80", "--seed", "5", "--hyperparams", *TINY]
    result = subprocess.run([sys.executable, "killed.py", *argv], capture_output=True, text=True, check=False)
    assert result.returncode == -signal.SIGKILL, result.stderr
    assert [row["timesteps"] for row in _monitor(RUN)] == [50, 100]  # the checkpoint is at 80
    assert (RUN / "train.lock").is_file() and _config(RUN)["status"] == "running"

    assert main(["train", "--resume", str(RUN), "--verbose", "0"]) == 0
    assert "taking over the stale lock" in capsys.readouterr().err
    rows = _monitor(RUN)
    assert len(rows) == 2  # 3 episodes logged for 2 played: the one ending at 100 came after the checkpoint
    assert [row["timesteps"] for row in rows] == [50, 130]
    assert rows[1]["t"] >= rows[0]["t"]  # the time column goes on from the last kept row
    assert _evaluated(RUN) == [50, 100, 150] and _config(RUN)["status"] == "complete"
    assert not (RUN / "train.lock").exists()


# -- 6. bad input leaves no folder behind ---------------------------------------------------------


class _OutOfMemory(BaseCallback):
    def _on_step(self) -> bool:
        raise RuntimeError("CUDA out of memory. Tried to allocate 4.80 GiB (GPU 0; 79.11 GiB total capacity)")


@pytest.mark.parametrize(
    ("overrides", "callbacks", "fragments"),
    [
        (["batch_size:-1"], [], ["batch_size=-1 is out of range"]),
        (
            ["policy_kwargs:dict(net_arch=[16], n_action_samples=10**12)"],
            [],
            ["out of memory building the model", "n_action_samples=1000000000000", "8 TB"],
        ),
        ([], [_OutOfMemory()], ["out of memory training (it asked for 4.80 GiB)", "n_action_samples=32"]),
    ],
)
def test_values_that_cannot_run_leave_no_run_folder(
    overrides, callbacks, fragments, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    (Path("logs/mqf") / f"{ENV}_1").mkdir(parents=True)
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main([*TRAIN, "-n", "100", "--hyperparams", *TINY, *overrides], callbacks=callbacks)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(f in err[0] for f in fragments), err
    assert os.listdir("logs/mqf") == [f"{ENV}_1"]  # no new run folder, the next run is still _2


# -- 7. replay buffer files ---------------------------------------------------------------------


def test_replay_buffer_keeps_the_filled_rows_and_resumes_exactly(interrupted, run, capsys):
    saved = interrupted[1]
    # SB3's pickle of this buffer is 68 MB (500 000 rows x 2 agents, all preallocated); 99 rows are filled.
    assert saved["pos"] == 99 and (run / "replay_buffer.npz").stat().st_size < 100_000

    class Check(BaseCallback):
        def _on_training_start(self) -> None:
            self.loaded = _buffer_state(self.model)

        def _on_step(self) -> bool:
            return True

    check = Check()
    assert main(["train", "--resume", str(run), "--verbose", "0"], callbacks=[check]) == 0
    assert _same_buffer(check.loaded, saved)
    assert not (run / "replay_buffer.npz").exists()  # removed after a completed run


def test_full_replay_buffer_round_trip(tmp_path):
    from sb3_mqf.zoo.build import build_model, build_vec_envs, prepare

    hyperparams, _ = prepare("mqf", ENV, [*TINY, "buffer_size:100"])
    venv, eval_env = build_vec_envs("mqf", ENV, hyperparams, seed=0)
    try:
        a, b = (build_model("mqf", hyperparams, venv, seed=0, device="cpu") for _ in range(2))
    finally:
        venv.close()
        eval_env.close()
    rng = np.random.default_rng(0)
    for array in storage_arrays(a.replay_buffer).values():
        array[:] = rng.standard_normal(array.shape)
    a.replay_buffer.pos, a.replay_buffer.full = 37, True  # wrapped around
    save_replay_buffer(a.replay_buffer, tmp_path / "rb.npz", num_timesteps=1234)
    assert load_replay_buffer(b.replay_buffer, tmp_path / "rb.npz") == 1234
    assert _same_buffer(_buffer_state(a), _buffer_state(b))


def test_a_budget_inside_the_warm_up_is_refused(tmp_path, capsys):
    """learning_starts at or past the budget would train nothing: one line, exit 2, no folder."""
    with pytest.raises(SystemExit) as exit_info:
        main([*TRAIN, "-n", "300", "-f", str(tmp_path), "--hyperparams", *TINY, "learning_starts:300"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "learning_starts=300 is not below the budget n_timesteps=300" in err[0]
    assert not any(tmp_path.iterdir())


# -- 8. values that would train on NaN, or train the wrong way ----------------------------------


@pytest.mark.parametrize("value", ["inf", "nan", "-inf"])
def test_non_finite_settings_are_refused_before_any_folder(value, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails(
        [*TRAIN, "-n", "100", "--hyperparams", *TINY, f"learning_rate:{value}"],
        capsys,
        "learning_rate=",
        "finite",
    )
    assert not Path("logs").exists()


@pytest.mark.parametrize("value", ["-1", "0"])
def test_a_gradient_norm_limit_that_is_not_positive_is_refused(value, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails(
        [*TRAIN, "-n", "100", "--hyperparams", *TINY, f"max_grad_norm:{value}"],
        capsys,
        f"max_grad_norm={value}",
    )


def test_the_api_refuses_the_same_values():
    from sb3_mqf import MADDPG, QF

    for kwargs, name in [
        (dict(learning_rate=float("inf")), "learning_rate"),
        (dict(learning_rate=-1e-3), "learning_rate"),
        (dict(max_grad_norm=-1.0), "max_grad_norm"),
    ]:
        with pytest.raises(ValueError, match=name):
            QF("MlpQFunctional", "Pendulum-v1", **kwargs)
    with pytest.raises(ValueError, match="critic_learning_rate"):
        MADDPG("MlpPolicy", ENV, critic_learning_rate=float("nan"))


@pytest.mark.parametrize("net_arch", [64, {"pi": [64], "qf": 64}, "64"])
@pytest.mark.parametrize("algo", ["MQF", "IDDPG", "MADDPG"])
def test_a_net_arch_that_is_no_list_of_sizes_names_the_value(algo, net_arch):
    import sb3_mqf

    policy = "MlpQFunctional" if algo == "MQF" else "MlpPolicy"
    with pytest.raises(ValueError, match=r"net_arch=.*64.*: give a list of hidden layer sizes"):
        getattr(sb3_mqf, algo)(policy, ENV, policy_kwargs={"net_arch": net_arch})


class _NaNReward:
    """A Pendulum whose reward turns NaN after a few steps."""

    def __new__(cls, after: int = 60):
        import gymnasium as gym

        class NaNReward(gym.Wrapper):
            steps = 0

            def step(self, action):
                obs, reward, term, trunc, info = self.env.step(action)
                self.steps += 1
                return obs, (float("nan") if self.steps > after else reward), term, trunc, info

        return NaNReward(gym.make("Pendulum-v1"))


def test_single_agent_qf_stops_at_a_non_finite_loss():
    from sb3_mqf import QF

    model = QF(
        "MlpQFunctional", _NaNReward(), learning_starts=20, batch_size=8, policy_kwargs=dict(net_arch=[8])
    )
    with pytest.raises(FloatingPointError, match=r"QF: the loss is nan at update \d+"):
        model.learn(400)


def test_a_run_whose_loss_turns_non_finite_is_marked_failed_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    err = _fails(
        [*TRAIN, "-n", "300", "--save-freq", "100", "--hyperparams", *TINY, "learning_rate:1.0e+30"],
        capsys,
        "the loss is",
        "marked failed",
    )
    assert str(RUN) in err
    assert _config(RUN)["status"] == "failed"


def test_repeated_seeds_are_refused_and_report_counts_a_seed_once(interrupted, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails(
        [*TRAIN, "-n", "100", "--seeds", "0", "1", "0", "--hyperparams", *TINY], capsys, "--seeds repeats 0"
    )
    assert not Path("logs").exists()
    # two complete runs of one seed (a copy of one run): the report counts it once and names the other
    src = interrupted[0]
    for name in ("a", "b"):
        shutil.copytree(src, Path("runs") / name)
        config = _config(Path("runs") / name)
        config["status"] = "complete"
        (Path("runs") / name / "config.yml").write_text(yaml.safe_dump(config))
    capsys.readouterr()
    assert main(["report", "-f", "runs"]) == 0
    out, err = capsys.readouterr()
    assert "(n=1)" in out and "(n=2)" not in out
    assert "leaving out 1 run(s) of a seed counted already" in err and str(Path("runs") / "a") in err


def test_a_value_too_big_to_compute_is_refused_at_once(tmp_path, monkeypatch, capsys):
    import time

    monkeypatch.chdir(tmp_path)
    started = time.monotonic()
    _fails(
        [*TRAIN, "-n", "100", "--hyperparams", *TINY, "gamma:9**9**9"], capsys, "gamma:9**9**9", "exponent"
    )
    assert time.monotonic() - started < 5


def test_a_failed_run_is_not_resumed(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails([*TRAIN, "-n", "300", "--hyperparams", *TINY, "learning_rate:1.0e+30"], capsys, "marked failed")
    before = (RUN / "config.yml").read_text()
    _fails(["train", "--resume", str(RUN)], capsys, "failed", "start a new run")
    assert (RUN / "config.yml").read_text() == before


@pytest.mark.parametrize(
    ("override", "fragments"),
    [
        ("device:cpu", ["key 'device' is set by the pipeline", "--device"]),
        ("verbose:2", ["key 'verbose' is set by the pipeline", "--verbose"]),
        ("mixer_kwargs:5", ["mixer_kwargs=5 must be a dict"]),
    ],
)
def test_keys_the_pipeline_sets_and_kwargs_that_are_no_dict_are_one_line(
    override, fragments, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    err = _fails([*TRAIN, "-n", "100", "--hyperparams", *TINY, override], capsys, *fragments)
    assert "multiple values" not in err and "not iterable" not in err
    assert not Path("logs").exists()


def test_resume_of_a_complete_run_says_nothing_to_do_and_nothing_else(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*TRAIN, "-n", "100", "--hyperparams", *TINY]) == 0
    before = (RUN / "config.yml").read_text()
    capsys.readouterr()
    assert main(["train", "--resume", str(RUN)]) == 0
    out, err = capsys.readouterr()
    assert f"{RUN}: complete at 100 env steps, nothing to do" in out and err == ""
    assert (RUN / "config.yml").read_text() == before


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--device", "foo"], ["--device 'foo' is not a torch device"]),
        (["--hyperparams", "policy_kwargs:dict(net_arch=[-1])"], ["net_arch=[-1]", "integers >= 1"]),
        (["--hyperparams", "policy_kwargs:dict(net_arch=[0])"], ["net_arch=[0]", "integers >= 1"]),
        (["--hyperparams", "policy_kwargs:dict(net_arch=64)"], ["net_arch=64", "list of hidden layer sizes"]),
    ],
)
def test_devices_and_layer_sizes_that_cannot_be_are_refused_before_any_folder(
    argv, fragments, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    hyperparams = (
        ["--hyperparams", *TINY] if "--hyperparams" not in argv else ["--hyperparams", *TINY, argv[1]]
    )
    extra = argv if "--hyperparams" not in argv else []
    _fails([*TRAIN, "-n", "100", *hyperparams, *extra], capsys, *fragments)
    assert not Path("logs").exists()


@pytest.mark.skipif(__import__("torch").cuda.is_available(), reason="needs a machine without CUDA")
def test_cuda_without_a_gpu_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails([*TRAIN, "-n", "100", "--device", "cuda", "--hyperparams", *TINY], capsys, "no CUDA GPU")


def test_evaluate_refuses_a_negative_seed_and_zero_fps(run, capsys):
    _fails(["evaluate", str(RUN), "--seed", "-5"], capsys, "--seed must be >= 0", "-5")
    _fails(["evaluate", str(RUN), "--gif", "x.gif", "--fps", "0"], capsys, "--fps must be >= 1")
    assert not Path("x.gif").exists() and not (RUN / "final_evaluation.json").exists()


def test_predict_refuses_a_nan_observation():
    from sb3_mqf import QF

    model = QF("MlpQFunctional", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]))
    obs = np.zeros((2, 3), np.float32)
    model.predict(obs, deterministic=True)
    obs[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"NaN or inf \(rows \[1\]\)"):
        model.predict(obs, deterministic=True)


@pytest.mark.parametrize(
    ("damage", "fragments"),
    [
        (
            lambda p: p.write_text("".join(p.read_text().splitlines(keepends=True)[1:])),
            ["0.monitor.csv", "header"],
        ),
        (lambda p: p.write_bytes(b"\xff\xfe\x00binary" * 10), ["0.monitor.csv"]),
    ],
)
def test_a_monitor_file_resume_cannot_parse_is_refused_not_wiped(run, capsys, damage, fragments):
    monitor = RUN / "0.monitor.csv"
    damage(monitor)
    before_monitor, before_config = monitor.read_bytes(), (RUN / "config.yml").read_text()
    _fails(["train", "--resume", str(RUN)], capsys, *fragments)
    assert monitor.read_bytes() == before_monitor and (RUN / "config.yml").read_text() == before_config


def test_a_refused_resume_writes_nothing(run, capsys):
    (RUN / "evaluations.npz").write_bytes(b"not an npz")
    before = (RUN / "config.yml").read_text()
    _fails(["train", "--resume", str(RUN)], capsys, "evaluations.npz")
    assert (RUN / "config.yml").read_text() == before
    assert _config(RUN)["status"] == "interrupted" and "resumed" not in _config(RUN)


def test_a_run_folder_naming_an_untrusted_env_factory_is_not_imported(run, tmp_path, capsys):
    marker = tmp_path / "touched"
    config = _config(RUN)
    config["env"] = "subprocess:run"
    config["hyperparams"]["env_kwargs"] = {"args": ["touch", str(marker)]}
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    for argv in (["evaluate", str(RUN)], ["train", "--resume", str(RUN)]):
        _fails(argv, capsys, "env factory 'subprocess:run'", "--trust-env")
    assert not marker.exists()


@pytest.mark.parametrize("damage", ["missing", "damaged"])
def test_report_names_a_run_it_cannot_value(run, capsys, damage):
    config = _config(RUN)
    config["status"] = "complete"
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    if damage == "missing":
        (RUN / "evaluations.npz").unlink()
    else:
        (RUN / "evaluations.npz").write_bytes(b"not an npz")
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:  # the only run: no table to show, and the line says so
        main(["report", "-f", "logs"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 2
    assert (
        "leaving out 1 run(s) without a value" in err[0]
        and str(RUN) in err[0]
        and "evaluations.npz" in err[0]
    )
    assert "no run under logs has a value yet" in err[1] and "--paper for the paper's numbers alone" in err[1]


@pytest.mark.parametrize("value", ["0", "-1", "(0, 'step')", "(1, 'week')", "[1]"])
def test_a_train_freq_sb3_would_assert_on_is_one_line(value, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails([*TRAIN, "-n", "100", "--hyperparams", *TINY, f"train_freq:{value}"], capsys, "train_freq=")
    assert not Path("logs").exists()


def test_a_model_saved_by_another_algorithm_is_refused(tmp_path):
    from sb3_mqf import IQF, MQF
    from sb3_mqf.envs import make_vec_env

    env = make_vec_env(ENV, n_envs=1, seed=0)
    small = dict(learning_starts=10, batch_size=8, policy_kwargs=dict(net_arch=[8], n_action_samples=16))
    MQF("MlpQFunctional", env, **small).save(tmp_path / "mqf")
    IQF("MlpQFunctional", env, **small).save(tmp_path / "iqf")
    with pytest.raises(ValueError, match="was saved by MQF, not by IQF: load it with MQF.load"):
        IQF.load(tmp_path / "mqf.zip")
    with pytest.raises(ValueError, match="was saved by IQF, not by MQF"):
        MQF.load(tmp_path / "iqf.zip")
    assert (
        type(MQF.load(tmp_path / "mqf.zip", env=env)) is MQF
        and MQF.load(tmp_path / "mqf.zip").saved_by == "MQF"
    )


POISON = '''
import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper
from sb3_mqf.envs import make_env


class Poison(BaseParallelWrapper):
    """2A2L whose second agent's reward is NaN from env step ``at`` on (0: its first observation)."""

    def __init__(self, env, at):
        super().__init__(env)
        self.at, self.steps = at, 0

    def reset(self, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        if self.at == 0:
            obs = {**obs, self.possible_agents[1]: np.full_like(obs[self.possible_agents[1]], np.nan)}
        return obs, infos

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        self.steps += 1
        if self.steps >= self.at:
            rewards = {**rewards, self.possible_agents[1]: float("nan")}
        return obs, rewards, terms, truncs, infos


def make(at=0):
    return Poison(make_env("LandmarkCapture-2A2L-v0"), at)
'''


@pytest.mark.parametrize("at", [0, 80])
def test_an_env_that_returns_nan_stops_in_one_line_and_leaves_no_running_folder(
    at, tmp_path, monkeypatch, capsys
):
    (tmp_path / "poisoned_env.py").write_text(POISON)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    argv = ["train", "--algo", "mqf", "--env", "poisoned_env:make", "--env-kwargs", f"at:{at}", "-n", "150"]
    err = _fails(
        [*argv, "--eval-freq", "50", "--eval-episodes", "1", "--verbose", "0", "--hyperparams", *TINY],
        capsys,
        "non-finite",
        "agent_1",
    )
    runs = list(Path("logs").glob("mqf/*")) if Path("logs").exists() else []
    if at == 0:  # caught by the check before training: no folder
        assert runs == [] and "after reset" in err
    else:  # during training: the folder stays, marked failed
        assert len(runs) == 1 and _config(runs[0])["status"] == "failed" and "marked failed" in err


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        (
            "LandmarkCapture-2A2L-v0:\n  n_timesteps: 100\n  policy: MlpQFunctional\n"
            "  policy_kwargs: \"__import__('os').system('true')\"\n",
            ["policy_kwargs", "may be called"],
        ),
        (
            "LandmarkCapture-2A2L-v0:\n  n_timesteps: 100\n  policy: MlpQFunctional\n  env_kwargs: oops\n",
            ["env_kwargs='oops' must be a dict"],
        ),
        (b"LandmarkCapture-2A2L-v0:\n  policy: \xff\xfe\n", ["not UTF-8 text"]),
    ],
)
def test_a_bad_conf_file_is_one_line(text, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    conf = tmp_path / "bad.yml"
    conf.write_bytes(text if isinstance(text, bytes) else text.encode())
    _fails([*TRAIN, "-n", "100", "--conf-file", str(conf)], capsys, "bad.yml", *fragments)
    assert not Path("logs").exists()


def test_a_final_evaluation_of_the_wrong_shape_is_one_line(run, capsys):
    config = _config(RUN)
    config["status"] = "complete"
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    (RUN / "final_evaluation.json").write_text('{"metrics": [1]}')
    _fails(["report", "-f", "logs"], capsys, "final_evaluation.json", "'metrics' is not a mapping")


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda c: c.pop("seed"), "needs algo, env, hyperparams and seed"),
        (lambda c: c.update(hyperparams=None), "hyperparams must be a mapping"),
    ],
)
def test_evaluate_of_a_config_missing_what_it_needs_is_one_line(run, capsys, edit, fragment):
    config = _config(RUN)
    edit(config)
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    _fails(["evaluate", str(RUN)], capsys, "config.yml", fragment)


def test_a_config_naming_another_env_is_not_called_damaged(run, capsys):
    config = _config(RUN)
    config["env"] = "LandmarkCapture-5A5L-v0"
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    err = _fails(
        ["evaluate", str(RUN), "--checkpoint"], capsys, "other spaces", "the config names another env"
    )
    assert "damaged" not in err


def test_a_lock_that_is_a_folder_is_one_line(run, capsys):
    (RUN / "train.lock").mkdir()
    before = (RUN / "config.yml").read_text()
    _fails(["train", "--resume", str(RUN)], capsys, "train.lock is a folder")
    assert (RUN / "config.yml").read_text() == before


def test_ctrl_c_to_the_parent_alone_says_what_each_run_came_to(tmp_path):
    """SIGINT to the parent of --n-jobs 2 only: the workers train on; the parent waits, then names each
    run's status (here complete) instead of claiming they were interrupted."""
    argv = [
        sys.executable,
        "-m",
        "sb3_mqf.zoo",
        *TRAIN,
        "-n",
        "150",
        "--seeds",
        "0",
        "1",
        "--n-jobs",
        "2",
        "-f",
        str(tmp_path / "logs"),
        "--hyperparams",
        *TINY,
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        # A shell's background job ignores SIGINT, and its children inherit that: give the CLI Python's handler.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler),
    )
    runs = [tmp_path / "logs" / "mqf" / f"{ENV}_{n}" for n in (1, 2)]
    deadline = time.monotonic() + 300  # a loaded machine starts two torch processes slowly
    while not all((run / "0.monitor.csv").exists() for run in runs):  # both workers are training
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)  # to the parent only: its workers are other processes
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "interrupted: waiting for the running jobs" in err
    for run in runs:
        assert f"{run}: complete" in err and _config(run)["status"] == "complete"


def test_an_optimizer_that_needs_a_closure_and_a_tensorboard_file_are_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    lbfgs = "policy_kwargs:dict(net_arch=[16], n_action_samples=32, optimizer_class=th.optim.LBFGS)"
    _fails(
        [*TRAIN, "-n", "100", "--hyperparams", *TINY, lbfgs], capsys, "optimizer_class=LBFGS needs a closure"
    )
    Path("tb").write_text("a file")
    _fails([*TRAIN, "-n", "100", "-tb", "tb", "--hyperparams", *TINY], capsys, "-tb tb: is a file")
    assert not Path("logs").exists()


def test_report_to_a_path_it_cannot_write_is_one_line(run, capsys):
    config = _config(RUN)
    config["status"] = "complete"
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    Path("a_file").write_text("not a folder")
    _fails(["report", "-f", "logs", "-o", "a_file/r.md"], capsys, "a_file/r.md", "Not a directory")


def test_a_gif_path_that_is_a_folder_is_one_line(run, capsys):
    Path("gif_folder").mkdir()
    config = _config(RUN)
    config["status"] = "complete"
    (RUN / "config.yml").write_text(yaml.safe_dump(config))
    _fails(["evaluate", str(RUN), "--checkpoint", "-n", "1", "--gif", "gif_folder"], capsys, "gif_folder")


class _DiskFull(BaseCallback):
    def _on_step(self) -> bool:
        if self.num_timesteps >= 240:
            import errno

            raise OSError(errno.ENOSPC, "No space left on device", "logs/mqf/x.tmp")
        return True


def test_a_full_disk_is_one_line_and_the_run_resumes_once_there_is_space(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main([*TRAIN, "-n", "150", "--save-freq", "50", "--hyperparams", *TINY], callbacks=[_DiskFull()])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0], err
    config = _config(RUN)
    assert config["status"] == "stopped" and "No space left" in config["stopped_by"]
    assert not (RUN / "train.lock").exists()
    assert main(["train", "--resume", str(RUN)]) == 0 and _config(RUN)["status"] == "complete"


def test_a_lock_that_cannot_be_written_leaves_no_empty_lock(tmp_path, monkeypatch):
    import errno

    from sb3_mqf.zoo.errors import ZooError
    from sb3_mqf.zoo.locks import RunLock

    real_fdopen = os.fdopen

    def full(fd, *args, **kwargs):
        handle = real_fdopen(fd, *args, **kwargs)
        handle.write = lambda text: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space left on device"))
        return handle

    monkeypatch.setattr(os, "fdopen", full)
    with pytest.raises(ZooError, match="cannot write the lock file"):
        RunLock(tmp_path).acquire()
    assert not (tmp_path / "train.lock").exists()


def test_resume_with_another_algo_or_env_is_refused(run, capsys):
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    _fails(
        ["train", "--algo", "iqf", "--resume", str(run)], capsys, "a run of algo mqf, not iqf", "drop --algo"
    )
    _fails(["train", "--env", "LandmarkCapture-5A5L-v0", "--resume", str(run)], capsys, f"a run of env {ENV}")
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_a_config_that_is_not_yaml_is_named_damaged(run, capsys):
    (run / "config.yml").write_text("algo: mqf\nenv: [unclosed\n")
    _fails(["evaluate", str(run), "-n", "1"], capsys, "config.yml is damaged", "restore it from a copy")


def test_plot_names_an_algorithm_without_runs(run, capsys):
    _fails(
        ["plot", "--algos", "nosuch", "-o", "p.png"],
        capsys,
        "--algos nosuch: no such runs under",
        "runs of: mqf",
    )


# -- 9. outputs, resumed runs and config fields -----------------------------------------------


def _complete(run_dir: Path, **fields) -> None:
    config = {**_config(run_dir), "status": "complete", **fields}
    (run_dir / "config.yml").write_text(yaml.safe_dump(config))


def _full_disk_after(limit: int):
    """A write that puts ``limit`` bytes on disk, then fails as a full disk does."""

    def write(path, data, *args, **kwargs):
        Path(path).write_bytes(data[:limit] if isinstance(data, bytes) else data[:limit].encode())
        raise OSError(28, "No space left on device")

    return write


def test_a_failed_report_or_plot_write_leaves_the_old_file_and_names_it(run, capsys, monkeypatch):
    _complete(run)
    Path("report.md").write_text("the old report\n")
    Path("curve.png").write_bytes(b"the old figure")
    with monkeypatch.context() as patch:
        patch.setattr(Path, "write_text", lambda self, data, *a, **k: _full_disk_after(4)(self, data))
        _fails(["report", "-o", "report.md"], capsys, "-o report.md", "No space left", "as it was")
    from matplotlib.figure import Figure

    with monkeypatch.context() as patch:
        patch.setattr(Figure, "savefig", lambda self, path, *a, **k: _full_disk_after(4)(path, b"PNG..."))
        _fails(["plot", "--env", ENV, "-o", "curve.png"], capsys, "-o curve.png", "No space left")
    assert Path("report.md").read_text() == "the old report\n"
    assert Path("curve.png").read_bytes() == b"the old figure"
    assert sorted(p.name for p in Path(".").iterdir()) == ["curve.png", "logs", "report.md"]  # no temporaries


def test_plot_writes_the_image_format_its_output_names(run, capsys):
    _complete(run)
    assert main(["plot", "--env", ENV, "-o", "curve.pdf"]) == 0
    assert Path("curve.pdf").read_bytes().startswith(b"%PDF")
    assert main(["plot", "-o", "figures"]) == 0  # no image suffix: a folder
    assert (Path("figures") / f"{ENV}_reward.png").is_file()


@pytest.mark.parametrize(
    "flags",
    [
        ["--hyperparams", "batch_size:64"],
        ["--conf-file", "other.yml"],
        ["--eval-freq", "50"],
        ["--eval-episodes", "3"],
        ["--save-freq", "100"],
        ["--seed", "9"],
    ],
)
def test_a_resumed_run_refuses_the_flags_it_would_ignore(run, capsys, flags):
    before = (run / "config.yml").read_text()
    _fails(
        ["train", "--resume", str(run), "-n", "200", *flags], capsys, flags[0], "a resumed run keeps those"
    )
    assert (run / "config.yml").read_text() == before


@pytest.mark.parametrize(
    ("override", "fragment"),
    [
        ("buffer_size:abc", "buffer_size must be a positive integer, got 'abc'"),
        ("learning_starts:abc", "learning_starts must be an integer >= 0, got 'abc'"),
        ("learning_starts:-5", "learning_starts must be an integer >= 0, got -5"),
        ("full_n_timesteps:abc", "full_n_timesteps must be a positive integer"),
        ("exploration_fraction:abc", "exploration_fraction='abc' must be a number (the default is 0.1)"),
        ("tau:fast", "tau='fast' must be a number"),
    ],
)
def test_a_count_that_is_not_one_is_named_before_any_folder(
    tmp_path, monkeypatch, capsys, override, fragment
):
    monkeypatch.chdir(tmp_path)
    _fails([*TRAIN, "-n", "100", "--hyperparams", *TINY, override], capsys, fragment)
    assert not Path("logs").exists()


def test_a_damaged_final_evaluation_leaves_its_run_out_of_the_report_by_name(run, capsys):
    _complete(run)
    other = run.with_name(f"{ENV}_2")
    shutil.copytree(run, other)
    _complete(other, seed=4)
    (other / "final_evaluation.json").write_text("{not json")
    capsys.readouterr()
    assert main(["report"]) == 0
    out, err = capsys.readouterr()
    assert "(n=1)" in out and err.count("\n") == 1
    assert f"leaving out 1 run(s): {other / 'final_evaluation.json'} is damaged" in err


@pytest.mark.parametrize(
    ("fields", "fragment"),
    [
        ({"timesteps": None}, "timesteps.env_steps.n_timesteps"),
        ({"timesteps": {"env_steps": {"n_timesteps": "many"}}}, "timesteps.env_steps.n_timesteps"),
        ({"hyperparams": {"env_kwargs": 5}}, "(its env_kwargs too)"),
    ],
)
def test_a_config_field_of_the_wrong_shape_is_one_line_naming_config_yml(run, capsys, fields, fragment):
    config = _config(run)
    for key, value in fields.items():
        config[key] = {**config[key], **value} if key == "hyperparams" else value
    (run / "config.yml").write_text(yaml.safe_dump(config))
    for argv in (
        ["report"],
        ["evaluate", str(run), "--checkpoint", "-n", "1"],
        ["train", "--resume", str(run)],
    ):
        _fails(argv, capsys, str(run / "config.yml"), fragment)


def test_evaluate_of_a_run_folder_refuses_the_flags_that_find_a_run(run, capsys):
    _fails(
        ["evaluate", str(run), "--algo", "iqf", "--exp-id", "7", "-f", "elsewhere"],
        capsys,
        "--algo, --exp-id, -f: these find a run",
    )


def test_evaluate_s_advice_fits_the_model_it_could_not_load(run, capsys):
    _complete(run)
    (run / f"{ENV}.zip").unlink()
    err = _fails(["evaluate", str(run), "-n", "1"], capsys, f"no model file {ENV}.zip")
    assert "has not finished" not in err  # it has: the final model is what is missing
    (run / "best_model.zip").write_bytes(b"not a zip")
    err = _fails(
        ["evaluate", str(run), "--load-best", "-n", "1"], capsys, "best_model.zip", "drop the option"
    )
    assert "--checkpoint" not in err and "--resume" not in err
