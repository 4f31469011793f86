"""The pipeline on any PettingZoo env (``--env module:callable``), checkpoint history and best model,
and schedules of cut budgets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_faults import _fails
from test_zoo import ENV, TINY, TRAIN, _InterruptAt

from sb3_mqf.zoo.build import build_model, build_vec_envs, prepare
from sb3_mqf.zoo.checkpoints import checkpoint_steps
from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.hyperparams import rebudget
from sb3_mqf.zoo.run_folder import RunFolder

SPREAD = "mpe2.simple_spread_v3:parallel_env"
WALKER = "pettingzoo.sisl.multiwalker_v10:parallel_env"
#: Tiny budgets: learning from env step 20, evaluations of one episode every 30 env steps.
SMALL = [
    "learning_starts:20",
    "train_freq:1",
    "buffer_size:500",
    "batch_size:16",
    "policy_kwargs:dict(net_arch=[8], n_action_samples=8)",
]
QUIET = ["--eval-freq", "30", "--eval-episodes", "1", "--verbose", "0", "--seed", "0"]


@pytest.mark.parametrize("algo", ["mqf", "cqf"])
@pytest.mark.parametrize(
    ("env_id", "env_kwargs"),
    [
        (SPREAD, ["continuous_actions:True", "N:2", "max_cycles:25"]),
        (WALKER, ["n_walkers:2", "shared_reward:True", "max_cycles:10"]),  # whole walkers as agents
    ],
)
def test_pettingzoo_env_trains_and_evaluates(algo, env_id, env_kwargs, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["train", "--algo", algo, "--env", env_id, "-n", "60", *QUIET, "--env-kwargs", *env_kwargs]
    assert main([*argv, "--hyperparams", *SMALL]) == 0
    folder = env_id.replace(":", "-")
    run = Path("logs") / algo / f"{folder}_1"
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["env"] == env_id and config["env_folder"] == folder and config["conf_entry"] == "default"
    assert config["layout"] == ("agents" if algo == "mqf" else "central") and config["n_agents"] == 2
    kwargs = config["hyperparams"]["env_kwargs"]
    assert kwargs["max_cycles"] in (10, 25) and (kwargs.get("continuous_actions") or kwargs["shared_reward"])
    assert (run / f"{folder}.zip").is_file() and config["status"] == "complete"
    assert main(["evaluate", "-f", "logs", "--algo", algo, "--env", env_id, "-n", "2"]) == 0
    assert json.loads((run / "final_evaluation.json").read_text())["model"] == f"{folder}.zip"
    assert main(["train", "--resume", str(run), "-n", "90", "--verbose", "0"]) == 0  # the same env again
    assert checkpoint_steps(run / f"{folder}.zip") == 90 * (2 if algo == "mqf" else 1)


@pytest.mark.parametrize(
    ("env_id", "env_kwargs", "fragments"),
    [
        ("nosuchmodule_xyz:parallel_env", [], ["no module named 'nosuchmodule_xyz'"]),
        (f"{SPREAD.split(':')[0]}:nope", [], ["module mpe2.simple_spread_v3 has no attribute 'nope'"]),
        ("mpe2.simple_spread_v3:__name__", [], ["is a str, not callable"]),
        ("mpe2.simple_spread_v3:env", ["continuous_actions:True"], ["not a PettingZoo ParallelEnv"]),
        (SPREAD, [], ["agent 'agent_0' has action space Discrete(5)", "continuous_actions=True"]),
        (
            "mpe2.simple_adversary_v3:parallel_env",
            ["continuous_actions:True"],
            ["but agent 'adversary_0' has", "all agents must share one observation space"],
        ),
        (SPREAD, ["continuous_actions:True", "nope:1"], ["cannot build", "nope"]),
        (SPREAD, ["continuous_actions"], ["malformed --env-kwargs entry 'continuous_actions'"]),
        (":parallel_env", [], ["expected module:callable"]),
    ],
)
def test_bad_pettingzoo_env_is_one_line(env_id, env_kwargs, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    extra = ["--env-kwargs", *env_kwargs] if env_kwargs else []
    _fails(["train", "--algo", "mqf", "--env", env_id, "-n", "60", *extra], capsys, *fragments)
    assert not Path("logs").exists()


def test_single_agent_qf_refuses_a_pettingzoo_env(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails(["train", "--algo", "qf", "--env", SPREAD], capsys, "qf is single-agent")


def test_checkpoint_history_best_model_and_their_evaluations(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [
        *TRAIN,
        "-n",
        "200",
        "--eval-freq",
        "50",
        "--save-freq",
        "50",
        "--keep-checkpoints",
        "2",
        "--seed",
        "1",
    ]
    assert main([*argv, "--hyperparams", *TINY, "learning_rate:lin_1e-3"]) == 0
    run = Path("logs/mqf") / f"{ENV}_1"
    assert [n for n, _ in RunFolder(run).history()] == [150, 200]  # environment steps; the last 2 kept
    assert checkpoint_steps(run / "rl_model_150_steps.zip") == 300  # SB3 timesteps of 2 agents
    with np.load(run / "evaluations.npz") as data:
        best = int(data["sb3_timesteps"][np.argmax(data["results"].mean(axis=1))])
    assert checkpoint_steps(run / "best_model.zip") == best
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["keep_checkpoints"] == 2
    # C: the cut budget keeps the full run's schedules, in environment steps
    assert config["schedules"] == {
        "full_budget": 500_000,
        "cut_budget": 200,
        "full_run_stopped_early": True,
        "exploration_env_steps": 50_000,
        "learning_rate_env_steps": 500_000,
    }
    assert config["hyperparams"]["exploration_fraction"] == pytest.approx(0.1 * 500_000 / 200)

    assert main(["evaluate", str(run), "-n", "2", "--load-checkpoint", "150"]) == 0
    result = json.loads((run / "evaluation_rl_model_150_steps.json").read_text())
    assert result["model"] == "rl_model_150_steps.zip"
    assert main(["evaluate", str(run), "-n", "2", "--load-best"]) == 0
    assert json.loads((run / "evaluation_best_model.json").read_text())["model"] == "best_model.zip"
    assert not (run / "final_evaluation.json").exists()  # report reads only the final model's evaluation
    capsys.readouterr()
    assert (
        main(["evaluate", str(run), "-n", "2", "--load-last-checkpoint", "--no-save"]) == 0
    )  # rl-zoo's name
    assert f"{run}, checkpoint.zip)" in capsys.readouterr().out
    _fails(
        ["evaluate", str(run), "--load-checkpoint", "100"],
        capsys,
        "no rl_model_100_steps.zip; available steps: 150, 200",
    )
    (run / "best_model.zip").unlink()
    _fails(["evaluate", str(run), "--load-best"], capsys, "no best_model.zip")


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--keep-checkpoints", "2"], "--keep-checkpoints needs --save-freq"),
        (["--save-freq", "50", "--keep-checkpoints", "-1"], "--keep-checkpoints must be >= 0"),
    ],
)
def test_bad_keep_checkpoints_is_one_line(extra, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _fails([*TRAIN, "-n", "100", *extra], capsys, fragment)


def test_history_keeps_the_last_k_or_all(tmp_path):
    (tmp_path / "checkpoint.zip").write_bytes(b"model")
    for steps in (10, 20, 30):
        RunFolder(tmp_path).save_history(steps, keep=0)
    assert [n for n, _ in RunFolder(tmp_path).history()] == [10, 20, 30]
    RunFolder(tmp_path).save_history(40, keep=2)
    assert [n for n, _ in RunFolder(tmp_path).history()] == [30, 40]
    assert (tmp_path / "rl_model_40_steps.zip").read_bytes() == b"model"


def test_resume_restores_the_best_evaluation_so_far(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = [
        *TRAIN,
        "-n",
        "250",
        "--eval-freq",
        "50",
        "--save-freq",
        "50",
        "--seed",
        "2",
        "--hyperparams",
        *TINY,
    ]
    assert main(argv, callbacks=[_InterruptAt(300)]) == 130
    run = Path("logs/mqf") / f"{ENV}_1"
    assert main(["train", "--resume", str(run), "--verbose", "0"]) == 0
    with np.load(run / "evaluations.npz") as data:
        assert data["timesteps"].tolist() == [50, 100, 150, 200, 250]
        best = int(data["sb3_timesteps"][np.argmax(data["results"].mean(axis=1))])
    assert checkpoint_steps(run / "best_model.zip") == best


def _model(hyperparams):
    venv, eval_env = build_vec_envs("mqf", ENV, hyperparams, seed=0)
    eval_env.close()
    model = build_model("mqf", hyperparams, venv, seed=0, device="cpu")
    venv.close()
    return model


def test_cut_budget_is_the_full_run_stopped_early():
    overrides = [*TINY, "learning_rate:lin_1e-3"]
    full, _ = prepare("mqf", ENV, overrides)
    cut, _ = prepare("mqf", ENV, overrides, n_timesteps=50_000)
    assert cut["full_n_timesteps"] == 500_000 and cut["exploration_fraction"] == pytest.approx(1.0)
    full_model, cut_model = _model(full), _model(cut)
    for step in (0, 10_000, 25_000, 50_000):  # environment steps
        p_full, p_cut = 1 - step / 500_000, 1 - step / 50_000  # SB3's progress_remaining of each run
        assert cut_model.exploration_schedule(p_cut) == pytest.approx(full_model.exploration_schedule(p_full))
        assert cut_model.lr_schedule(p_cut) == pytest.approx(full_model.lr_schedule(p_full))
    assert full_model.exploration_schedule(1 - 50_000 / 500_000) == pytest.approx(0.05)  # decayed at 50 000
    # an explicit exploration_fraction is a fraction of the cut budget, as given
    given, _ = prepare("mqf", ENV, [*TINY, "exploration_fraction:0.2"], n_timesteps=50_000)
    assert given["exploration_fraction"] == 0.2
    # a resumed run's new budget keeps the schedules' lengths in environment steps
    rebudget(cut, 100_000)
    assert cut["exploration_fraction"] * 100_000 == pytest.approx(50_000)
    assert cut["full_n_timesteps"] == 500_000


def test_a_factory_module_whose_own_import_fails_is_named(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    Path("broken_factory.py").write_text("import nonexistent_dependency_zzz\n")
    _fails(
        ["train", "--algo", "mqf", "--env", "broken_factory:parallel_env", "-n", "60"],
        capsys,
        "importing broken_factory: no module named 'nonexistent_dependency_zzz'",
    )
