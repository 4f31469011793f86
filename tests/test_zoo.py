"""The experiment pipeline: YAML entries, overrides, the counting convention and the CLI end to end."""

from __future__ import annotations

import ast
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback

from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.zoo import random_policy
from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.build import build_model, build_vec_envs, prepare
from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import CONFIG_DIR, parse_overrides, to_sb3_timesteps
from sb3_mqf.zoo.run_folder import load_config
from sb3_mqf.zoo.safe_eval import safe_eval
from sb3_mqf.zoo.stats import (
    bootstrap_ci,
    clipped_interval,
    end_trend,
    iqm,
    mean_ci,
    pooled_iqm,
    probability_of_improvement,
)

ROOT = Path(__file__).resolve().parents[1]

ENV = "LandmarkCapture-2A2L-v0"
#: A tiny MQF: 16-unit coefficient net, 32 sampled actions, learning after 50 env steps.
TINY = [
    "learning_starts:50",
    "buffer_size:2000",
    "batch_size:32",
    "policy_kwargs:dict(net_arch=[16], n_action_samples=32)",
]
TRAIN = [
    "train",
    "--algo",
    "mqf",
    "--env",
    ENV,
    "--eval-freq",
    "100",
    "--eval-episodes",
    "2",
    "--verbose",
    "0",
]


def _entries() -> list[tuple[str, str]]:
    """(algo, env id) for every entry every algorithm reads (a variant reads another's file)."""
    out = []
    for algo, spec in ALGOS.items():
        out += [
            (algo, env_id) for env_id in yaml.safe_load((CONFIG_DIR / f"{spec.config_stem}.yml").read_text())
        ]
    return out


#: Envs that no YAML lists, to build the ``default`` entries on (with their env_kwargs).
UNLISTED = {
    "single": ("MountainCarContinuous-v0", None),
    "multi": ("mpe2.simple_spread_v3:parallel_env", ["continuous_actions:True", "N:2"]),
}


def test_every_algorithm_has_a_yaml_with_all_scenarios():
    from sb3_mqf.envs.registry import ENV_IDS

    entries = _entries()
    for algo in ALGOS:
        envs = {e for a, e in entries if a == algo} - {"default"}
        assert envs == ({"Pendulum-v1"} if algo == "qf" else set(ENV_IDS)), algo


@pytest.mark.parametrize(("algo", "env_id"), _entries())
def test_yaml_entry_builds_model_and_env(algo, env_id):
    env_kwargs = None
    if env_id == "default":  # the entry of envs the file does not list
        env_id, env_kwargs = UNLISTED["single" if algo == "qf" else "multi"]
    hyperparams, _ = prepare(algo, env_id, ["buffer_size:1000"], env_kwargs=env_kwargs)
    venv, eval_env = build_vec_envs(algo, env_id, hyperparams, seed=0)
    try:
        model = build_model(algo, hyperparams, venv, seed=0, device="cpu")
        factor = indices_per_copy(venv)
        assert factor == (venv.n_agents if ALGOS[algo].layout() == "agents" else 1)
        # The YAML counts environment steps; SB3 gets them times the agents on the agents layout.
        assert model.learning_starts == hyperparams["learning_starts"] * factor
        assert model.buffer_size == 1000 * factor
        assert model.gamma == hyperparams["gamma"] and model.tau == hyperparams.get("tau", model.tau)
        assert model.train_freq.frequency == hyperparams["train_freq"]
        if "mixer" in hyperparams:
            assert model.policy.mixer is not None
        if algo.startswith("maddpg"):
            assert model.reward == ("team" if algo == "maddpg_team" else "individual")
        if "critic_learning_rate" in hyperparams:
            assert model.critic_learning_rate == hyperparams["critic_learning_rate"]
    finally:
        venv.close()
        eval_env.close()


def test_paper_values_in_yamls():
    """Spot checks against the appendix: budgets, update periods, action samples, DDPG learning rates."""
    mqf = yaml.safe_load((CONFIG_DIR / "mqf.yml").read_text())
    assert mqf["PredatorPrey-SPP-v0"]["n_timesteps"] == 120_000 * 50
    assert mqf["MultiWalkerLegs-4A2W-v0"]["n_timesteps"] == 30_000 * 500
    assert mqf["PredatorPrey-ICPP-v0"]["train_freq"] == 50 and mqf[ENV]["train_freq"] == 1
    assert "n_action_samples=10000" in mqf["MultiWalkerLegs-2A1W-v0"]["policy_kwargs"]
    assert yaml.safe_load((CONFIG_DIR / "mqf_qmix.yml").read_text())[ENV]["mixer"] == "qmix"
    iddpg = yaml.safe_load((CONFIG_DIR / "iddpg.yml").read_text())
    assert iddpg[ENV]["learning_rate"] == 2.5e-5 and iddpg[ENV]["critic_learning_rate"] == 2.5e-4
    assert iddpg["PredatorPrey-ICPP-v0"]["train_freq"] == 10
    cddpg = yaml.safe_load((CONFIG_DIR / "cddpg.yml").read_text())
    assert cddpg["PredatorPrey-ICPP-v0"]["train_freq"] == 50 and cddpg[ENV]["train_freq"] == 10
    maddpg = yaml.safe_load((CONFIG_DIR / "maddpg.yml").read_text())
    assert maddpg["MultiWalkerLegs-2A1W-v0"]["critic_learning_rate"] == 1e-2


def test_a_variant_reads_its_base_file_with_its_key_set(tmp_path):
    """maddpg_team is maddpg.yml with reward: team in every entry, a --conf-file's too; no YAML
    in zoo_configs/ is read by no algorithm."""
    from sb3_mqf.zoo.hyperparams import load_entry

    for variant, base in (("maddpg_team", "maddpg"), ("matd3_team", "matd3")):
        for env_id in yaml.safe_load((CONFIG_DIR / f"{base}.yml").read_text()):
            entry, path = load_entry(variant, env_id)
            base_entry, base_path = load_entry(base, env_id)
            assert path == base_path and base_entry["reward"] == "individual"
            assert entry == {**base_entry, "reward": "team"}
    mine = tmp_path / "mine.yml"
    mine.write_text((CONFIG_DIR / "maddpg.yml").read_text())
    assert load_entry("maddpg_team", ENV, mine)[0]["reward"] == "team"
    read = {spec.config_stem for spec in ALGOS.values()}
    assert {path.stem for path in CONFIG_DIR.glob("*.yml")} == read


def test_parse_overrides():
    parsed = parse_overrides(
        [
            "learning_rate:0.01",
            "mixer=qmix",
            "train_freq:=(1, 'episode')",
            "share_parameters:true",
            "learning_starts:1e3",
            "policy_kwargs:dict(net_arch=[64], activation_fn=nn.ReLU)",
            "learning_rate2:lin_1e-3",
        ]
    )
    assert parsed["learning_rate"] == 0.01
    assert parsed["mixer"] == "qmix"
    assert parsed["train_freq"] == (1, "episode")
    assert parsed["share_parameters"] is True
    assert parsed["learning_starts"] == 1000.0
    assert parsed["policy_kwargs"] == "dict(net_arch=[64], activation_fn=nn.ReLU)"  # kept as written
    assert parsed["learning_rate2"] == "lin_1e-3"
    for bad in ["learning_rate", "=3", "policy_kwargs:dict(net_arch=[64]", "x:[1, 2", "policy_kwargs:3"]:
        with pytest.raises(ZooError, match="malformed --hyperparams entry|policy_kwargs"):
            parse_overrides([bad])


def test_safe_eval_runs_no_code():
    import torch as th
    import torch.nn as nn

    assert safe_eval("dict(net_arch=[64, 64], activation_fn=nn.Tanh)") == {
        "net_arch": [64, 64],
        "activation_fn": nn.Tanh,
    }
    assert safe_eval("-2 * 1e-3") == pytest.approx(-2e-3)
    assert safe_eval("th.optim.Adam") is th.optim.Adam
    assert safe_eval("(1, 'episode')") == (1, "episode")
    assert (safe_eval("2e-4"), safe_eval("-1"), safe_eval("inf")) == (2e-4, -1, float("inf"))
    for bad in [
        "__import__('os').system('true')",
        "open('x')",
        "nn.Module.__subclasses__()",
        "nn.__dict__",
        "th.load",
        "th.load('model.pt')",
        "lambda: 0",
        "[x for x in (1, 2)]",
        "'a' * 3",
        "list(1)",
    ]:
        with pytest.raises(ValueError) as exc:
            safe_eval(bad)
        assert len(str(exc.value).splitlines()) == 1, bad


def test_counting_convention_and_lin_schedule():
    assert to_sb3_timesteps({"n_timesteps": 500_000, "eval_freq": 10_000, "save_freq": None}, 5) == {
        "n_timesteps": 2_500_000,
        "eval_freq": 50_000,
        "save_freq": None,
    }
    hyperparams, _ = prepare("mqf", ENV, ["learning_rate:lin_1e-3", "buffer_size:100", "batch_size:32"])
    venv, eval_env = build_vec_envs("mqf", ENV, hyperparams, seed=0)
    model = build_model("mqf", hyperparams, venv, seed=0, device="cpu")
    assert model.lr_schedule(1.0) == pytest.approx(1e-3) and model.lr_schedule(0.5) == pytest.approx(5e-4)
    venv.close()
    eval_env.close()


def test_mean_ci_is_students_t():
    # t_{0.975, df}: 12.706 for df = 1, 4.303 for df = 2; the sample std of both samples is 1.
    mean, half, n = mean_ci([1.0, 2.0, 3.0])
    assert (mean, n) == (2.0, 3) and half == pytest.approx(4.3027 / np.sqrt(3), rel=1e-4)
    mean, half, n = mean_ci([0.5, 0.5 + np.sqrt(2)])
    assert n == 2 and half == pytest.approx(12.7062 / np.sqrt(2), rel=1e-4)
    assert np.isnan(mean_ci([1.0])[1]) and mean_ci([])[2] == 0


def test_iqm_bootstrap_and_probability_of_improvement():
    assert iqm([1, 2, 3, 4, 100]) == 3.0  # one value trimmed from each end of five
    assert iqm([5, 1, 4, 2, 3, 6, 7, 8]) == 4.5  # the middle four
    rates = np.array([0.9, 1.0, 1.0, 1.0, 0.95])
    low, high = bootstrap_ci([rates], pooled_iqm)
    assert 0.9 <= low <= iqm(rates) <= high <= 1.0  # a percentile interval stays in a rate's range
    assert bootstrap_ci([[0.5]], pooled_iqm) == (float("nan"),) * 2 or np.isnan(
        bootstrap_ci([[0.5]], pooled_iqm)[0]
    )
    # P(X > Y) counts pairs of runs, ties half; averaged over scenarios
    assert probability_of_improvement([np.array([1.0, 3.0])], [np.array([2.0, 2.0])])[0] == 0.5
    p, low, high = probability_of_improvement(
        [np.array([3.0, 4.0, 5.0]), np.array([2.0, 2.0])], [np.array([0.0, 1.0, 2.0]), np.array([2.0, 2.0])]
    )
    assert p == 0.75 and low == 0.75 and high == 0.75  # every resample keeps both scenarios' order
    assert clipped_interval(0.98, 0.05, (0.0, 1.0)) == pytest.approx((0.93, 1.0))


def test_end_trend_tests_the_seeds_slopes_over_the_last_quarter():
    steps = np.arange(1, 21) * 1000.0
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 1.0, (5, 20))
    # Flat until 15 000 steps, then climbing 2 per 1 000: still rising, by about 10 over the last 5 000.
    climbing = np.where(steps > 15_000, (steps - 15_000) / 500.0, 0.0) + noise
    change, p = end_trend(steps, climbing)
    assert p < 0.01 and change == pytest.approx(10.0, abs=2.5)
    # Climbing early, flat over the last quarter: not rising, whatever the early climb.
    levelled = np.minimum(steps / 500.0, 20.0) + noise
    change, p = end_trend(steps, levelled)
    assert p > 0.05 and abs(change) < 2.5
    assert end_trend(steps, climbing[:1]) is None  # one seed: no test
    assert end_trend(steps[:3], climbing[:, :3]) is None  # under 3 points in the last quarter


def test_cli_end_to_end(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*TRAIN, "-n", "300", "--seeds", "0", "1", "--hyperparams", *TINY]) == 0
    runs = [Path("logs/mqf") / f"{ENV}_{i}" for i in (1, 2)]
    for seed, run in enumerate(runs):
        for name in [f"{ENV}.zip", "config.yml", "evaluations.npz", "evaluations.csv", "0.monitor.csv"]:
            assert (run / name).is_file(), name
        config = yaml.safe_load((run / "config.yml").read_text())
        assert config["seed"] == seed and config["label"] == "MQF" and config["indices_per_copy"] == 2
        assert config["timesteps"]["env_steps"]["n_timesteps"] == 300
        assert config["timesteps"]["sb3_timesteps"] == {
            "n_timesteps": 600,
            "learning_starts": 100,
            "buffer_size": 4000,
            "eval_freq": 200,
            "save_freq": None,
        }
        with np.load(run / "evaluations.npz") as data:
            assert data["timesteps"].tolist() == [100, 200, 300]  # environment steps
            assert data["sb3_timesteps"].tolist() == [200, 400, 600]
            assert data["results"].shape == (3, 2) and data["success"].shape == (3, 2)
            assert set(np.unique(data["success"])) <= {0.0, 1.0}
            assert np.all(data["ep_lengths"] == 50)
            csv_rows = (run / "evaluations.csv").read_text().splitlines()
            assert csv_rows[0].startswith("timesteps,sb3_timesteps,reward_mean")
            assert float(csv_rows[-1].split(",")[2]) == pytest.approx(data["results"][-1].mean(), rel=1e-4)
    last_evals = [float(np.load(run / "evaluations.npz")["results"][-1].mean()) for run in runs]
    capsys.readouterr()

    assert main(["evaluate", str(runs[0]), "-n", "4", "--gif", "ep.gif"]) == 0
    out = capsys.readouterr().out
    assert "team reward" in out and "success" in out and "95% CI" in out
    final = json.loads((runs[0] / "final_evaluation.json").read_text())
    assert final["n_episodes"] == 4 and final["metrics"]["length"]["mean"] == 50.0
    assert Path("ep.gif").stat().st_size > 0

    assert main(["plot", "--env", ENV, "-o", "curve.png"]) == 0
    assert main(["plot", "--env", ENV, "--metric", "success", "-o", "success.png"]) == 0
    assert Path("curve.png").read_bytes()[:4] == b"\x89PNG" and Path("success.png").stat().st_size > 0

    capsys.readouterr()
    assert main(["report", "--paper"]) == 0
    report = capsys.readouterr().out
    row = next(line for line in report.splitlines() if line.startswith("| MQF |"))
    # Seed 0: the 4-episode final evaluation; seed 1: its last training-time evaluation.
    values = [final["metrics"]["reward"]["mean"], last_evals[1]]
    mean, half, _ = mean_ci(values)
    assert f"{mean:.2f} ± {half:.2f} (n=2) vs 80.46 ± 0.57" in row
    assert "| CQF | – vs 32.64 ± 4.26" in report and "Table 2" in report
    assert main(["report", "--per-seed"]) == 0
    per_seed = capsys.readouterr().out.split("### Per seed: 2A2L")[1].splitlines()
    assert per_seed[2] == "| method | seed | Team Reward | Success Rate | from |"
    assert per_seed[4].startswith(f"| MQF | 0 | {values[0]:.2f} | ") and per_seed[4].endswith(
        "| 4 final episodes |"
    )
    assert (
        per_seed[5].startswith(f"| MQF | 1 | {values[1]:.2f} | ")
        and "last training evaluation" in per_seed[5]
    )

    # --statistics: IQM tables, sample efficiency and training time, aggregates over scenarios
    monkeypatch.setattr(random_policy, "EPISODES", 20)
    assert main(["report", "--statistics"]) == 0
    stats = capsys.readouterr()
    assert "measuring a uniform random policy on LandmarkCapture-2A2L-v0 (20 episodes" in stats.err
    iqm_row = next(
        line for line in stats.out.split("Interquartile mean")[1].splitlines() if line.startswith("| MQF |")
    )
    assert f"| MQF | {iqm(values):.2f} (n=2) |" in iqm_row  # no bootstrap interval under 5 seeds
    efficiency = next(line for line in stats.out.splitlines() if line.startswith("| 2A2L | MQF | 2 |"))
    assert "not reached" in efficiency and " min |" in efficiency
    assert "| P(MQF > IQF) | – | no scenario with runs of both |" in stats.out
    random_reward = json.loads(Path("logs/random_policy.json").read_text())[ENV]["metrics"]["reward"]
    normalised = (np.array(values) - random_reward) / (80.46 - random_reward)  # the paper's best: MQF
    assert f"| MQF | {iqm(normalised):.2f} [" in stats.out
    assert main(["report", "--statistics"]) == 0  # measured once, then read from the folder
    assert "measuring" not in capsys.readouterr().err

    # The committed study's layout, one level deeper (results/reduced_budget/<scenario>/<algo>/<run>/), reads the same.
    shutil.copytree("logs", "results/2a2l")
    assert main(["report", "-f", "results", "--paper"]) == 0
    assert row in capsys.readouterr().out.splitlines()
    # --env: one scenario's columns only, and only the table that has them
    assert main(["report", "-f", "results", "--paper", "--env", ENV]) == 0
    one = capsys.readouterr().out
    assert "2A2L Team Reward" in one and "5A5L" not in one and "Table 2" not in one
    assert f"| MQF | {mean:.2f} ± {half:.2f} (n=2) vs 80.46 ± 0.57 |" in one
    with pytest.raises(SystemExit) as exit_info:
        main(["report", "--env", "Nope-v0"])
    assert exit_info.value.code == 2
    assert "--env Nope-v0: no runs under logs and not one of the paper's scenarios" in capsys.readouterr().err
    # a run of another budget in the same tree is refused, not pooled into the same mean
    longer = Path("results/longer/mqf") / f"{ENV}_1"
    shutil.copytree(runs[1], longer)
    config = yaml.safe_load((longer / "config.yml").read_text())
    config["timesteps"]["env_steps"]["n_timesteps"] = 900
    (longer / "config.yml").write_text(yaml.safe_dump(config))
    for command in (["report", "-f", "results"], ["plot", "-f", "results", "--env", ENV, "-o", "x.png"]):
        with pytest.raises(SystemExit):
            main(command)
        assert (
            "MQF on LandmarkCapture-2A2L-v0 has runs of different budgets: 300 steps"
            in capsys.readouterr().err
        )


class _InterruptAt(BaseCallback):
    """Raise KeyboardInterrupt (what Ctrl-C does) once SB3 has counted ``at`` timesteps."""

    def __init__(self, at: int):
        super().__init__()
        self.at = at

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt
        return True


def test_interrupt_saves_model_and_resume_continues(tmp_path, monkeypatch, capsys):
    from sb3_mqf import MQF

    monkeypatch.chdir(tmp_path)
    code = main([*TRAIN, "-n", "300", "--seed", "3", "--hyperparams", *TINY], callbacks=[_InterruptAt(300)])
    assert code == 130
    run = Path("logs/mqf") / f"{ENV}_1"
    model = MQF.load(run / f"{ENV}.zip")  # the interrupted run left a loadable model
    assert model.num_timesteps == 300  # SB3 timesteps: 150 env steps of 2 agents
    assert (run / "checkpoint.zip").is_file() and (run / "replay_buffer.npz").is_file()
    assert load_config(run)["status"] == "interrupted" and not (run / "train.lock").exists()
    with np.load(run / "evaluations.npz") as data:
        assert data["timesteps"].tolist() == [100]

    capsys.readouterr()
    assert main(["train", "--resume", str(run), "--verbose", "0"]) == 0
    assert "empty replay buffer" not in capsys.readouterr().err  # the buffer came back too
    assert MQF.load(run / f"{ENV}.zip").num_timesteps == 600
    with np.load(run / "evaluations.npz") as data:
        assert data["timesteps"].tolist() == [100, 200, 300]
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["resumed"][0]["from_env_steps"] == 150 and config["seed"] == 3
    assert not (run / "replay_buffer.npz").exists()  # removed after a completed run
    assert config["status"] == "complete"

    # Extending a finished run: --resume without a folder picks the latest run, -n raises the budget.
    capsys.readouterr()
    assert main(["train", "--algo", "mqf", "--env", ENV, "--resume", "-n", "400", "--verbose", "0"]) == 0
    extended = MQF.load(run / f"{ENV}.zip")
    assert extended.num_timesteps == 800
    # Its buffer was dropped at the end: the warm-up (50 env steps) comes again before any update.
    assert "fills with warm-up actions" in capsys.readouterr().err and extended.learning_starts == 600 + 100


def test_tensorboard_flag_writes_event_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*TRAIN, "-n", "100", "--seed", "0", "-tb", "--hyperparams", *TINY]) == 0
    events = list((Path("logs/mqf") / f"{ENV}_1" / "tb").rglob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0


def test_tensorboard_is_in_the_dev_extra():
    """``bash scripts/setup.sh`` installs ``.[dev]``: -tb must work after it."""
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert any(req.startswith("tensorboard") for req in extras["dev"])
    assert re.search(r'-e "\.\[dev[],]', (ROOT / "scripts" / "setup.sh").read_text())


def test_tensorboard_missing_is_one_line(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "tensorboard" else real(name, *a)
    )
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main([*TRAIN, "-n", "100", "-tb", "--hyperparams", *TINY])
    assert exc.value.code == 2 and "-tb needs TensorBoard" in capsys.readouterr().err
    assert not Path("logs").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--algo", "nope", "--env", ENV], "unknown algorithm 'nope'; valid algorithms: qf, cqf"),
        (["train", "--algo", "mqf", "--env", "Nope-v0"], "unknown env id 'Nope-v0'; valid env ids for mqf"),
        (["train", "--algo", "mfq", "--env", ENV], "unknown algorithm 'mfq' (did you mean mqf?); valid"),
        (
            ["train", "--algo", "mqf", "--env", "LandmarkCaptur-2A2L-v0"],
            "unknown env id 'LandmarkCaptur-2A2L-v0' (did you mean LandmarkCapture-2A2L-v0?)",
        ),
        (["train", "--algo", "qf", "--env", "Pendulm-v1"], "'Pendulm-v1' (did you mean Pendulum-v1?)"),
        (["train", "--algo", "mqf", "--env", ENV, "--seed", "-2"], "seed -2: a seed is >= 0, or -1 to draw"),
        (["train", "--algo", "qf", "--env", ENV], "qf is single-agent"),
        (
            ["train", "--algo", "mqf", "--env", ENV, "--hyperparams", "lr"],
            "malformed --hyperparams entry 'lr'",
        ),
        (
            ["train", "--algo", "mqf", "--env", ENV, "--hyperparams", "learnin_rate:0.1"],
            "--hyperparams: entry 'LandmarkCapture-2A2L-v0': MQF does not take key 'learnin_rate'",
        ),
        (["evaluate", "."], "is not a run folder"),
        (["train", "--resume", "."], "is not a run folder"),
        (["plot", "--env", ENV, "-f", "nowhere"], "log folder nowhere does not exist"),
        (["train", "--algo", "mqf"], "train needs --algo and --env"),
        (["train", "--algo", "mqf", "--env", ENV, "-n", "x"], "invalid int value"),
    ],
)
def test_bad_input_exits_with_one_line(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not Path("logs").exists()  # nothing was created


def test_unknown_yaml_key_names_key_file_and_env(tmp_path, capsys):
    conf = tmp_path / "bad.yml"
    conf.write_text(f"{ENV}:\n  n_timesteps: 100\n  policy: MlpQFunctional\n  mixr: vdn\n")
    with pytest.raises(SystemExit) as exc:
        main(["train", "--algo", "mqf", "--env", ENV, "--conf-file", str(conf), "-f", str(tmp_path / "logs")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert f"{conf}: entry '{ENV}': MQF does not take key 'mixr'" in err and len(err.splitlines()) == 1


def test_old_configs_read_timestep_factor_as_indices_per_copy(tmp_path):
    config = {"algo": "mqf", "env": ENV, "seed": 0, "hyperparams": {}, "timestep_factor": 2}
    (tmp_path / "config.yml").write_text(yaml.safe_dump(config))
    loaded = load_config(tmp_path)
    assert loaded["indices_per_copy"] == 2 and "timestep_factor" not in loaded


def test_zoo_imports_form_a_dag_with_cli_on_top():
    zoo = ROOT / "sb3_mqf" / "zoo"
    for path in zoo.glob("*.py"):
        imported = {
            node.module
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.ImportFrom) and node.module
        }
        if path.name != "__main__.py":
            assert "sb3_mqf.zoo.cli" not in imported, path.name


def test_pyproject_lists_every_package():
    """A package mapped to another folder (zoo_configs/) rules out discovery: the list must be complete."""
    tomllib = pytest.importorskip("tomllib")
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {
        ".".join(init.parent.relative_to(ROOT).parts) for init in (ROOT / "sb3_mqf").rglob("__init__.py")
    }
    assert set(setuptools["packages"]) == on_disk | {"sb3_mqf.zoo_configs"}
    assert setuptools["package-dir"]["sb3_mqf.zoo_configs"] == "zoo_configs"


def test_every_algorithm_reads_its_yaml_from_the_installed_package():
    """``zoo_configs/`` is the package ``sb3_mqf.zoo_configs``: an install of any kind, editable or
    from a wheel, reads each algorithm's YAML from the package it imports, wherever that lives."""
    from importlib import resources

    from sb3_mqf.zoo.hyperparams import load_entry

    package = resources.files("sb3_mqf.zoo_configs")
    assert CONFIG_DIR == Path(str(package))
    for algo in ALGOS:
        stem = ALGOS[algo].config_stem
        assert package.joinpath(f"{stem}.yml").is_file(), algo
        _, path = load_entry(algo, ENV)
        assert path == CONFIG_DIR / f"{stem}.yml"


def test_the_version_is_pyprojects_as_installed():
    from importlib.metadata import version

    import sb3_mqf

    assert sb3_mqf.__version__ == version("sb3-mqf")


def test_python_dash_m_runs_the_cli():
    result = subprocess.run(
        [sys.executable, "-m", "sb3_mqf.zoo", "train", "--algo", "nope", "--env", ENV],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2 and "unknown algorithm 'nope'" in result.stderr


def test_one_torch_thread_per_run_is_the_default_and_recorded(tmp_path, monkeypatch):
    import torch

    monkeypatch.chdir(tmp_path)
    try:
        assert main([*TRAIN, "-n", "100", "--seed", "0", "--hyperparams", *TINY]) == 0
        assert (
            yaml.safe_load(Path(f"logs/mqf/{ENV}_1/config.yml").read_text())["machine"]["torch_threads"] == 1
        )
        assert main([*TRAIN, "-n", "100", "--seed", "1", "--num-threads", "2", "--hyperparams", *TINY]) == 0
        assert (
            yaml.safe_load(Path(f"logs/mqf/{ENV}_2/config.yml").read_text())["machine"]["torch_threads"] == 2
        )
    finally:
        torch.set_num_threads(1)
