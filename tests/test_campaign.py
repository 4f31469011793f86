"""experiments/campaign.py: the committed studies load and build, a study's cells run as Ray tasks
and are collected and committed as each finishes, a collected cell is not run again, and a
campaign cell trains exactly what ``sb3-mqf train`` trains."""

from __future__ import annotations

import gzip
import json
import subprocess
from datetime import datetime, timedelta, timezone
from pathlib import Path

import campaign
import numpy as np
import pytest
from test_zoo import ENV, TINY, TRAIN

from sb3_mqf.zoo.build import prepare
from sb3_mqf.zoo.cli import main as sb3_mqf
from sb3_mqf.zoo.hyperparams import load_entry

ROOT = Path(__file__).resolve().parents[1]

BUDGET = 200
STUDY = f"""
out: results/tiny
logs: logs/tiny
arms:
  mse:
    algo: mqf
    label: MQF, MSE
    hyperparams: [loss:mse]
lines:
  - env: {ENV}
    budget: {BUDGET}
    seeds: 2
    arms: [mqf, mse]
    eval_freq: 100
    eval_episodes: 2
    final_episodes: 4
    final_n_envs: 2
    hyperparams: {json.dumps(TINY)}
"""


@pytest.mark.parametrize("study", sorted((ROOT / "experiments/studies").glob("*.yml")), ids=lambda p: p.stem)
def test_every_committed_study_loads_and_every_cell_is_a_run_train_accepts(study):
    """A known algorithm with a YAML entry for the env, a budget past the warm-up and within the
    paper's, the arm's overrides accepted."""
    loaded = campaign.load_study(study)
    assert loaded.cells and loaded.out.parent == ROOT / "results"
    for arm, env, budget, extra in {(c.arm, c.env, c.budget, c.hyperparams) for c in loaded.cells}:
        hyperparams, _ = prepare(arm.algo, env, [*extra, *arm.hyperparams] or None, n_timesteps=budget)
        full_budget = load_entry(arm.algo, env)[0]["n_timesteps"]
        assert int(hyperparams["learning_starts"]) < budget <= int(full_budget), (arm, env)


def test_the_cells_interleave_seeds_across_arms_and_collected_ones_are_left_out(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "study.yml").write_text(STUDY)
    study = campaign.load_study("study.yml")
    assert [(c.arm.name, c.seed) for c in study.cells] == [("mqf", 0), ("mse", 0), ("mqf", 1), ("mse", 1)]
    assert dict(study.cells[0].protocol)["eval_freq"] == 100 and study.cells[1].arm.hyperparams == (
        "loss:mse",
    )
    dest = tmp_path / "results/tiny/2a2l/mse/seed0"
    assert study.dest(study.cells[1]) == dest
    dest.mkdir(parents=True)
    (dest / "final_evaluation.json").write_text("{}")
    assert campaign.main(["list", "study.yml"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        f"mqf on {ENV}, seed 0, {BUDGET} env steps",
        f"mqf on {ENV}, seed 1, {BUDGET} env steps",
        f"mse on {ENV}, seed 1, {BUDGET} env steps",
    ]
    assert campaign.main(["list", "study.yml", "--arms", "mse", "--seeds", "1"]) == 0
    assert capsys.readouterr().out == f"mse on {ENV}, seed 1, {BUDGET} env steps\n"


@pytest.mark.parametrize(
    "text, fragment",
    [
        (None, "cannot read the study"),
        ("out: results/x\nlogs: logs/x\n", "a non-empty list of lines"),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 0, arms: [mqf]}]\n",
            "line 1: seeds must be a count > 0",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 1, arms: [mqf], seed: 3}]\n",
            "line 1: expected a mapping of",
        ),
        (
            "out: r\nlogs: l\narms: {x: {label: X}}\nlines: [{env: E, budget: 10, seeds: 1, arms: [x]}]\n",
            "arms: x:",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 1, arms: [mqf], hyperparams: [tau]}]\n",
            "KEY:VALUE",
        ),
        (
            "out: r\nlogs: l\narms: [x]\nlines: [{env: E, budget: 10, seeds: 1, arms: [mqf]}]\n",
            "arms: expected a mapping",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 1, arms: [mfq]}]\n",
            "line 1: mfq: neither an arm",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 1, arms: [mqf], final_episodes: 0}]\n",
            "final_episodes must be",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 1, arms: [mqf], authors_protocol: 1}]\n",
            "true or false",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 2, arms: [mqf]}, {env: E, budget: 20, seeds: 1, arms: [mqf]}]\n",
            "line 2: mqf on E, seed 0 is a cell of an earlier line too",
        ),
        (
            "out: r\nlogs: l\narms: {x: {algo: nosuch}}\nlines: [{env: E, budget: 10, seeds: 1, arms: [x]}]\n",
            "arms: x: algo 'nosuch' is not one of",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: true, seeds: 1, arms: [mqf]}]\n",
            "budget (env steps > 0)",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: true, arms: [mqf]}]\n",
            "seeds must be a count",
        ),
        (
            "out: r\nlogs: l\nlines: [{env: E, budget: 10, seeds: 1, arms: [mqf, mqf]}]\n",
            "line 1: arms lists an arm twice",
        ),
    ],
)
def test_a_bad_study_is_one_line_naming_the_file_and_entry(tmp_path, capsys, text, fragment):
    path = tmp_path / "study.yml"
    if text is not None:
        path.write_text(text)
    assert campaign.main(["list", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"campaign: {path}: ") and fragment in err, err


def test_an_unknown_tier_or_arm_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "study.yml").write_text(STUDY)
    assert campaign.main(["list", "study.yml", "--arms", "huber"]) == 2
    assert "no arm huber (it has mqf, mse)" in capsys.readouterr().err
    assert campaign.main(["list", "study.yml", "--only", "LandmarkCapture-5A5L-v0"]) == 2
    assert f"no env LandmarkCapture-5A5L-v0 (it has {ENV})" in capsys.readouterr().err
    assert campaign.main(["list", "study.yml", "--seeds", "2"]) == 2
    assert "no seed 2 (it has 0, 1)" in capsys.readouterr().err


def test_out_and_logs_are_the_repository_s_folders_wherever_the_command_runs(tmp_path, monkeypatch):
    (tmp_path / ".git").mkdir()
    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments/study.yml").write_text(STUDY)
    monkeypatch.chdir(tmp_path / "experiments")
    study = campaign.load_study("study.yml")
    assert study.out == tmp_path / "results/tiny" and study.logs == tmp_path / "logs/tiny"


def test_an_earlier_evaluation_of_another_protocol_is_not_taken_for_the_final_one(tmp_path):
    """A checkpoint's evaluation, or one with other episodes, copies, seed or protocol, left in the
    run folder by an earlier ``evaluate``, is measured again."""
    final = {"checkpoint": False, "seed": 1000, "n_episodes": 4, "n_envs": 2, "protocol": "starts"}
    options = ["-n", "4", "--n-envs", "2"]
    path = tmp_path / "final_evaluation.json"
    path.write_text(json.dumps(final))
    assert campaign._measured_as(path, options)
    for change in (
        {"checkpoint": True},
        {"seed": 0},
        {"n_episodes": 10},
        {"n_envs": 1},
        {"protocol": "authors"},
    ):
        path.write_text(json.dumps({**final, **change}))
        assert not campaign._measured_as(path, options), change
    path.write_text(json.dumps({**final, "n_episodes": 10, "n_envs": 1, "protocol": "authors"}))
    assert campaign._measured_as(path, ["--protocol", "authors", "-n", "10"])
    path.write_text("{not json")
    assert not campaign._measured_as(path, options)


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout


def test_a_study_runs_collects_and_commits_each_cell_and_trains_what_train_trains(
    tmp_path, monkeypatch, capsys, local_ray
):
    monkeypatch.chdir(tmp_path)
    _git(tmp_path, "init", "-q")
    _git(
        tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "start"
    )
    monkeypatch.setenv("GIT_AUTHOR_NAME", "t")
    monkeypatch.setenv("GIT_AUTHOR_EMAIL", "t@t")
    monkeypatch.setenv("GIT_COMMITTER_NAME", "t")
    monkeypatch.setenv("GIT_COMMITTER_EMAIL", "t@t")
    (tmp_path / "study.yml").write_text(STUDY)

    assert campaign.main(["run", "study.yml", "--seeds", "0", "--commit"]) == 0
    out = capsys.readouterr().out
    assert "0 of 2 cells collected, 2 to run, 2 at a time" in out and out.count("done: ") == 2
    for arm in ("mqf", "mse"):
        dest = tmp_path / f"results/tiny/2a2l/{arm}/seed0"
        names = {p.name for p in dest.iterdir()}
        assert names == {
            "config.yml",
            "evaluations.csv",
            "evaluations.npz",
            "final_evaluation.json",
            "0.monitor.csv.gz",
        }
        final = json.loads((dest / "final_evaluation.json").read_text())
        assert final["n_episodes"] == 4 and final["seed"] == 1000 and final["n_envs"] == 2
        assert gzip.decompress((dest / "0.monitor.csv.gz").read_bytes()).startswith(b"#")
    log = _git(tmp_path, "log", "--format=%s")
    assert (
        log.count("Campaign study: ") == 2 and "mse on LandmarkCapture-2A2L-v0, seed 0, 200 env steps" in log
    )
    assert _git(tmp_path, "status", "--porcelain", "results") == ""

    # Collected cells are not run again; the rest of the study is.
    assert campaign.main(["run", "study.yml", "--seeds", "0"]) == 0
    assert "all 2 cells collected" in capsys.readouterr().out

    # A cell whose arm's collected cells took longer than is left before the deadline is not started.
    for arm in ("mqf", "mse"):
        config = tmp_path / f"results/tiny/2a2l/{arm}/seed0/config.yml"
        config.write_text(config.read_text().replace("training_seconds:", "training_seconds: 1.0e+6 #"))
    soon = (datetime.now() + timedelta(minutes=10)).isoformat(timespec="minutes")
    assert campaign.main(["run", "study.yml", "--seeds", "1", "--deadline", soon]) == 1
    out, err = capsys.readouterr()
    assert out.count("not started: ") == 2 and "it would not end by the deadline" in out
    assert "2 of 2 cells did not finish; run the same command again" in err
    assert not (tmp_path / "results/tiny/2a2l/mqf/seed1").exists()

    # The same cell through `sb3-mqf train` and `sb3-mqf evaluate`, as the campaign's shell runner did.
    run = tmp_path / "train/mqf" / f"{ENV}_1"
    argv = [*TRAIN, "-n", str(BUDGET), "--seed", "0", "-f", "train", "--save-freq", str(BUDGET // 10)]
    assert sb3_mqf([*argv, "--no-progress", "--hyperparams", *TINY]) == 0
    assert sb3_mqf(["evaluate", str(run), "-n", "4", "--n-envs", "2", "--seed", "1000"]) == 0
    ours = tmp_path / "results/tiny/2a2l/mqf/seed0"
    with np.load(ours / "evaluations.npz") as a, np.load(run / "evaluations.npz") as b:
        assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    theirs = json.loads((run / "final_evaluation.json").read_text())
    assert json.loads((ours / "final_evaluation.json").read_text())["metrics"] == theirs["metrics"]


def test_a_failed_cell_is_kept_and_named_not_run_again(tmp_path, monkeypatch, capsys):
    """A cell whose run failed for good (``status: failed``) is reported with what to do, and no
    task starts for it."""
    from sb3_mqf.zoo.run_folder import RunFolder
    from sb3_mqf.zoo.sweep import cell_jobs

    monkeypatch.chdir(tmp_path)
    (tmp_path / "study.yml").write_text(STUDY)
    study = campaign.load_study("study.yml")
    cell = study.cells[0]
    hyperparams, conf = prepare("mqf", ENV, list(cell.hyperparams), n_timesteps=BUDGET)
    ((_, job),), _ = cell_jobs(
        "mqf",
        ENV,
        [0],
        hyperparams,
        conf,
        log_folder=study.log_folder(cell),
        eval_freq=100,
        eval_episodes=2,
        save_freq=None,
        device="cpu",
        command="test",
    )
    run = RunFolder(job.run_dir)
    run.write_config({**run.load_config(), "status": "failed", "failed_by": "ValueError: boom"})
    monkeypatch.setattr(campaign, "_run_calls", lambda *a: pytest.fail("no task may start"))
    assert campaign.main(["run", "study.yml", "--arms", "mqf", "--seeds", "0"]) == 1
    out, err = capsys.readouterr()
    assert f"failed: {cell}: {job.run_dir}: status failed (kept, not run again)" in out
    assert "1 of 1 cells did not finish" in err and "fix the cause and move the folder away" in err
    assert err.count("\n") == 1


def test_a_ray_the_program_started_is_used_and_its_warning_names_the_command(local_ray, capsys):
    """Under a Ray that an embedding program started, the runner uses it as it is and warns, in its
    own name, that the env modules reach the workers only through that program's ``runtime_env``."""
    import ray

    from sb3_mqf.zoo.ray_tasks import connect

    assert connect(ray, None, 2, ["/envs/my_env.py"], "campaign") is False
    err = capsys.readouterr().err
    assert err.startswith("campaign: Ray was started by this program") and "/envs/my_env.py" in err


def test_list_gives_the_training_time_of_the_arm_s_collected_cells(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "study.yml").write_text(STUDY)
    for seed, seconds in ((0, 120.0), (1, 200.0)):
        dest = tmp_path / f"results/tiny/2a2l/mse/seed{seed}"
        dest.mkdir(parents=True)
        (dest / "config.yml").write_text(f"status: complete\ntraining_seconds: {seconds}\n")
        if seed == 0:
            (dest / "final_evaluation.json").write_text("{}")  # seed 1 trained, not collected
    assert campaign.main(["list", "study.yml", "--seeds", "1"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        f"mqf on {ENV}, seed 1, {BUDGET} env steps",
        f"mse on {ENV}, seed 1, {BUDGET} env steps: about 2 min of training (median of 1 collected)",
    ]


def test_a_deadline_is_the_next_such_time_or_a_date_and_time_to_come():
    now = datetime(2026, 12, 18, 18, 0)
    assert campaign.parse_deadline("19:30", now) == datetime(2026, 12, 18, 19, 30).timestamp()
    assert campaign.parse_deadline("7:05", now) == datetime(2026, 12, 19, 7, 5).timestamp()
    assert campaign.parse_deadline("2026-12-20T01:00", now) == datetime(2026, 12, 20, 1, 0).timestamp()
    with_offset = datetime(2026, 12, 20, 1, 0, tzinfo=timezone(timedelta(hours=1)))  # the same moment
    assert campaign.parse_deadline(with_offset.isoformat(), now) == with_offset.timestamp()
    for text, fragment in (
        ("25:00", "expected HH:MM"),
        ("soon", "expected HH:MM"),
        ("2026-12-18T17:00", "past"),
    ):
        with pytest.raises(campaign.ZooError, match=f"--deadline {text}: .*{fragment}"):
            campaign.parse_deadline(text, now)


def test_a_cell_starts_only_if_its_expected_time_ends_by_the_deadline(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "study.yml").write_text(STUDY)
    dest = tmp_path / "results/tiny/2a2l/mse/seed0"
    dest.mkdir(parents=True)
    (dest / "config.yml").write_text("training_seconds: 600\n")
    (dest / "final_evaluation.json").write_text("{}")
    study = campaign.load_study("study.yml")
    seen = {}
    monkeypatch.setattr(campaign, "_run_calls", lambda study, calls, *a: seen.update(calls) or 0)
    deadline = 2_000_000_000.0
    campaign.run_study(study, study.cells, 1, False, "test", deadline)
    start_by = {cell.arm.name + str(cell.seed): call[3] for cell, call in seen.items()}
    assert start_by == {"mqf0": deadline, "mqf1": deadline, "mse1": deadline - 600}
    # In the task, a start past its time is refused before any training (the job is not touched).
    result = campaign.train_and_evaluate("run", object(), {}, start_by=1.0)
    assert result == {"code": 0, "status": "not started", "message": "it would not end by the deadline"}
