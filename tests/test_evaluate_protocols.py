"""``sb3-mqf evaluate --protocol``: today's many-starts evaluation and the authors' walker test."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from test_zoo import ENV, TINY, TRAIN

from sb3_mqf.common.action_sampling import ActionSampler
from sb3_mqf.zoo import evaluate
from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.evaluate import evaluate_episodes
from sb3_mqf.zoo.run_folder import RunFolder, evaluation_file, load_config

EPISODE_STEPS = 50  # 2A2L episodes never end early
#: A tiny MQF run of 300 env steps (six 2A2L episodes), the model the protocols evaluate.
TINY_RUN = [
    *TRAIN,
    "-n",
    "300",
    "--seed",
    "0",
    "--eval-freq",
    "150",
    "--device",
    "cpu",
    "--hyperparams",
    *TINY,
]


@pytest.fixture
def draws(monkeypatch) -> dict[str, int]:
    """Counts of the sampler's fresh draws (``sample``) and fixed-set reads (``evaluation_set``)."""
    counts = {"sample": 0, "evaluation_set": 0}
    for name in counts:
        original = getattr(ActionSampler, name)

        def counted(self, _original=original, _name=name):
            counts[_name] += 1
            return _original(self)

        monkeypatch.setattr(ActionSampler, name, counted)
    return counts


@pytest.fixture
def env_copies(monkeypatch) -> list[dict]:
    """Every env ``evaluate`` builds: ``n_envs``, the ``seed`` it is built with, its first observation
    (``first``) and the actions played on it (``actions``)."""
    calls: list[dict] = []
    original = evaluate.build_vec_env

    def recorded(algo, env_id, hyperparams, n_envs, seed, *args, **kwargs):
        env = original(algo, env_id, hyperparams, n_envs, seed, *args, **kwargs)
        call = {"n_envs": n_envs, "seed": seed, "first": None, "actions": []}
        calls.append(call)
        reset, step = env.reset, env.step

        def recorded_reset():
            obs = reset()
            if call["first"] is None:
                call["first"] = obs.copy()
            return obs

        def recorded_step(actions):
            call["actions"].append(np.array(actions))
            return step(actions)

        env.reset, env.step = recorded_reset, recorded_step
        return env

    monkeypatch.setattr(evaluate, "build_vec_env", recorded)
    return calls


def _first_observation(run: Path, n_envs: int, seed: int) -> np.ndarray:
    from sb3_mqf.zoo.build import build_vec_env
    from sb3_mqf.zoo.run_folder import load_config

    config = load_config(run)
    env = build_vec_env(config["algo"], config["env"], config["hyperparams"], n_envs, seed)
    try:
        return env.reset()
    finally:
        env.close()


def _check_returns(result: dict, n_episodes: int) -> None:
    returns = result["episode_returns"]
    assert len(returns) == n_episodes == result["n_episodes"] == result["metrics"]["reward"]["n"]
    assert np.mean(returns) == pytest.approx(result["metrics"]["reward"]["mean"], rel=1e-12, abs=1e-12)
    assert np.std(returns, ddof=1) == pytest.approx(result["metrics"]["reward"]["std"], rel=1e-12)


def test_starts_is_the_default_and_records_protocol_copies_and_returns(run, draws, env_copies, capsys):
    assert main(["evaluate", str(run), "-n", "4", "--n-envs", "2", "--seed", "1000", "--device", "cpu"]) == 0
    assert "4 greedy episodes, mean +- 95% CI" in capsys.readouterr().out
    assert [(c["n_envs"], c["seed"]) for c in env_copies] == [(2, 1000)]
    # one greedy step for both copies per env step, all over the fixed set
    assert draws == {"sample": 0, "evaluation_set": 2 * EPISODE_STEPS}
    result = RunFolder(run).read_final_evaluation()
    assert result["protocol"] == "starts" and result["n_envs"] == 2 and result["candidate_set"] == "fixed"
    assert result["seed"] == 1000 and result["model"] == f"{ENV}.zip"
    # Loading the model reseeds the copies with the run's training seed; evaluate seeds them again
    # with --seed, so copy c starts from 1000 + c, not from a training start.
    training_seed = load_config(run)["seed"]
    assert result["env_seed"] == 1000 != training_seed
    assert np.array_equal(env_copies[0]["first"], _first_observation(run, 2, 1000))
    assert not np.array_equal(env_copies[0]["first"], _first_observation(run, 2, training_seed))
    _check_returns(result, 4)
    assert '"episode_returns": [' in (run / "final_evaluation.json").read_text()  # one line, not one a line
    assert not (run / "final_evaluation_authors.json").exists()
    assert main(["evaluate", str(run), "--n-envs", "4", "--no-save", "--device", "cpu"]) == 0
    assert "100 greedy episodes" in capsys.readouterr().out  # -n's default is unchanged


def test_authors_protocol_plays_one_copy_ten_episodes_with_fresh_candidates(run, draws, env_copies, capsys):
    assert main(["evaluate", str(run), "--n-envs", "2", "-n", "2", "--seed", "7", "--device", "cpu"]) == 0
    default = (run / "final_evaluation.json").read_text()
    draws.update(sample=0, evaluation_set=0)
    env_copies.clear()
    capsys.readouterr()

    assert main(["evaluate", str(run), "--protocol", "authors", "--seed", "7", "--device", "cpu"]) == 0
    out = capsys.readouterr().out
    assert "10 greedy episodes on one env copy (seed 7, fresh candidate actions at every step" in out
    assert "final_evaluation_authors.json (report reads final_evaluation.json only)" in out
    # one copy, reset with --seed once: one start per run on a walker
    assert [(c["n_envs"], c["seed"]) for c in env_copies] == [(1, 7)]
    assert np.array_equal(env_copies[0]["first"], _first_observation(run, 1, 7))
    # a fresh draw at every step of the 10 episodes, never the fixed set
    assert draws == {"sample": 10 * EPISODE_STEPS, "evaluation_set": 0}
    result = RunFolder(run).read_final_evaluation("final_evaluation_authors.json")
    assert result["protocol"] == "authors" and result["n_envs"] == 1 and result["candidate_set"] == "fresh"
    assert result["seed"] == result["env_seed"] == 7
    _check_returns(result, 10)
    assert (run / "final_evaluation.json").read_text() == default  # the default file is left as it was
    assert RunFolder(run).read_final_evaluation()["protocol"] == "starts"


def test_fresh_candidates_follow_the_seed_and_the_fixed_set_does_not(run, env_copies):
    def actions(protocol: str, seed: int = 5, **kwargs) -> np.ndarray:
        """The actions of 2 episodes on one copy (2A2L's sparse team reward often ties)."""
        evaluate_episodes(run, 2, 1, seed, device="cpu", protocol=protocol, **kwargs)
        played = env_copies[-1]["actions"]
        assert len(played) == 2 * EPISODE_STEPS
        return np.stack(played)

    def distinct(played: np.ndarray) -> int:
        return len(np.unique(played.reshape(-1, played.shape[-1]), axis=0))

    # authors: the draws come from torch seeded with the seed (sample_seed; the CLI's --seed), so
    # the same seed repeats the evaluation and another seed changes it on the same start
    torch.manual_seed(123)
    first = actions("authors", sample_seed=0)
    torch.manual_seed(456)  # whatever the caller's generator did before
    assert np.array_equal(actions("authors", sample_seed=0), first)
    assert not np.array_equal(actions("authors", sample_seed=1), first)
    assert np.array_equal(actions("authors"), actions("authors", sample_seed=5))  # defaults to the seed
    # a fresh set at every step: far more distinct actions than a fixed set of 50 candidates allows
    assert distinct(first) > 50
    # starts: the fixed set of 50 does not depend on torch's generator
    torch.manual_seed(0)
    fixed = actions("starts")
    torch.manual_seed(1)
    assert np.array_equal(actions("starts"), fixed)
    assert distinct(fixed) <= 50
    # authors' start is --seed's: same draws, another start, other observations
    evaluate_episodes(run, 1, 1, 6, device="cpu", protocol="authors", sample_seed=0)
    assert np.array_equal(env_copies[-1]["first"], _first_observation(run, 1, 6))
    assert not np.array_equal(_first_observation(run, 1, 6), _first_observation(run, 1, 5))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--n-envs", "2"],
            "--protocol authors plays one env copy (one start per run, as the authors' code)",
        ),
        (["--n-envs", "2", "--no-save"], "got --n-envs 2: leave --n-envs out or set it to 1"),
    ],
)
def test_authors_protocol_refuses_several_copies(run, extra, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", str(run), "--protocol", "authors", *extra])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not list(run.glob("*evaluation*.json"))


def test_unknown_protocol_is_one_line(run, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", str(run), "--protocol", "nope"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'nope'" in err and len(err.strip().splitlines()) == 1


def test_evaluation_files_by_model_and_protocol():
    assert evaluation_file(f"{ENV}.zip", ENV) == "final_evaluation.json"
    assert evaluation_file(f"{ENV}.zip", ENV, "authors") == "final_evaluation_authors.json"
    assert evaluation_file("checkpoint.zip", ENV, "authors") == "final_evaluation_authors.json"
    assert evaluation_file("best_model.zip", ENV, "starts") == "evaluation_best_model.json"
    assert evaluation_file("best_model.zip", ENV, "authors") == "evaluation_best_model_authors.json"


def test_report_reads_the_default_file_old_or_new(run, capsys):
    logs = run.parents[1]
    assert main(["evaluate", str(run), "-n", "2", "--device", "cpu"]) == 0
    assert main(["evaluate", str(run), "--protocol", "authors", "-n", "3", "--device", "cpu"]) == 0
    default = RunFolder(run).read_final_evaluation()
    authors = RunFolder(run).read_final_evaluation("final_evaluation_authors.json")
    assert default["metrics"]["reward"]["mean"] != authors["metrics"]["reward"]["mean"]
    capsys.readouterr()

    def per_seed_row() -> str:
        assert main(["report", "-f", str(logs), "--per-seed"]) == 0
        out = capsys.readouterr().out.split("### Per seed: 2A2L")[1]
        return next(line for line in out.splitlines() if line.startswith("| MQF | 0 |"))

    row = per_seed_row()
    assert row.startswith(f"| MQF | 0 | {default['metrics']['reward']['mean']:.2f} | ")
    assert row.endswith("| 2 final episodes |")
    # a file written before the protocol fields existed reads as before
    old = {
        k: v
        for k, v in default.items()
        if k not in ("protocol", "n_envs", "candidate_set", "episode_returns")
    }
    (run / "final_evaluation.json").write_text(json.dumps(old, indent=2))
    assert per_seed_row() == row


def test_report_reads_the_authors_protocol_when_asked_and_names_runs_without_it(run, tmp_path, capsys):
    from sb3_mqf.zoo.cli import main as cli

    folder = tmp_path / "two"
    shutil.copytree(run, folder / "with")
    shutil.copytree(run, folder / "without")
    for name in ("with", "without"):
        for old in (folder / name).glob("final_evaluation*.json"):
            old.unlink()
    assert cli(["evaluate", str(folder / "with"), "--protocol", "authors", "-n", "2", "--seed", "5"]) == 0
    authors = RunFolder(folder / "with").read_final_evaluation("final_evaluation_authors.json")
    capsys.readouterr()
    assert cli(["report", "-f", str(folder), "--protocol", "authors", "--per-seed"]) == 0
    out, err = capsys.readouterr()
    assert "protocol authors" in out and f"{authors['metrics']['reward']['mean']:.2f}" in out
    assert "leaving out 1 run(s) without a 'authors' final evaluation" in err and "without" in err


def test_the_file_keeps_every_episode_s_metrics(run):
    assert main(["evaluate", str(run), "-n", "3", "--seed", "1000", "--device", "cpu"]) == 0
    result = RunFolder(run).read_final_evaluation()
    metrics = result["episode_metrics"]
    assert set(metrics) == set(result["metrics"]) - {"reward"}
    for name, values in metrics.items():
        assert len(values) == 3
        assert np.mean(values) == pytest.approx(result["metrics"][name]["mean"])


def test_all_seeds_evaluates_the_latest_run_of_every_seed(trained, tmp_path, capsys):
    logs = tmp_path / "logs"
    for number, seed in ((1, 0), (2, 1), (3, 0)):  # seed 0 twice: its later run (3) counts
        copy = logs / "mqf" / f"{ENV}_{number}"
        shutil.copytree(trained, copy)
        config = (copy / "config.yml").read_text().replace("\nseed: 0\n", f"\nseed: {seed}\n")
        (copy / "config.yml").write_text(config)
    args = [
        "evaluate",
        "--algo",
        "mqf",
        "--env",
        ENV,
        "-f",
        str(logs),
        "--all-seeds",
        "-n",
        "2",
        "--device",
        "cpu",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert [f"{ENV}_{n}" in out for n in (1, 2, 3)] == [False, True, True]
    assert not (logs / "mqf" / f"{ENV}_1" / "final_evaluation.json").exists()
    assert (logs / "mqf" / f"{ENV}_2" / "final_evaluation.json").exists()
    with pytest.raises(SystemExit) as exited:
        main(["evaluate", str(logs / "mqf" / f"{ENV}_2"), "--all-seeds"])
    assert exited.value.code == 2
    assert "--all-seeds takes --algo and --env" in capsys.readouterr().err


def test_stochastic_acts_as_in_training_into_its_own_file(run, draws, capsys):
    assert main(["evaluate", str(run), "-n", "2", "--stochastic", "--seed", "1000", "--device", "cpu"]) == 0
    assert "2 episodes acting as in training (protocol stochastic)" in capsys.readouterr().out
    assert draws["sample"] == 2 * EPISODE_STEPS and draws["evaluation_set"] == 0  # fresh candidates each step
    result = json.loads((run / "final_evaluation_stochastic.json").read_text())
    assert result["protocol"] == "stochastic" and result["candidate_set"] == "fresh"
    assert not (run / "final_evaluation.json").exists()  # report's file is the greedy one


def test_stochastic_with_another_protocol_is_refused(run, capsys):
    with pytest.raises(SystemExit) as exited:
        main(["evaluate", str(run), "-n", "2", "--stochastic", "--protocol", "authors"])
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert (
        "--stochastic is --protocol stochastic, not authors: give one of them" in err and err.count("\n") == 1
    )
