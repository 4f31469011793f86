"""The YAML's update ratio (gradient steps per environment step) is kept whatever the number of env copies."""

from __future__ import annotations

import warnings

import pytest

from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.zoo.build import build_model, build_vec_env, prepare
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import updates_per_vec_step


@pytest.mark.parametrize(
    ("train_freq", "gradient_steps", "n_copies", "expected"),
    [
        (50, 1, 1, (50, 1)),  # one copy: SB3's unit is the env step
        (50, 1, 5, (10, 1)),  # 5 copies: a gradient step every 10 VecEnv steps = 50 env steps
        (1, 1, 4, (1, 4)),  # 4 env steps per VecEnv step, each with its gradient step
        (2, 1, 4, (1, 2)),
        (10, 3, 2, (5, 3)),
        ((50, "step"), 1, 5, ((10, "step"), 1)),
        ((2, "episode"), 1, 4, ((2, "episode"), 1)),  # episodes: SB3 already counts every copy's
        (4, -1, 2, (4, -1)),  # SB3's "as many as collected"
    ],
)
def test_updates_per_vec_step(train_freq, gradient_steps, n_copies, expected):
    assert updates_per_vec_step(train_freq, gradient_steps, n_copies) == expected


def test_a_ratio_no_schedule_keeps_is_refused():
    with pytest.raises(
        ZooError, match=r"n_envs=4 copies cannot keep 1 gradient step\(s\) every 50 env steps"
    ):
        updates_per_vec_step(50, 1, 4)
    with pytest.raises(ZooError, match="n_envs=3"):
        updates_per_vec_step(2, 1, 3)


@pytest.mark.parametrize(
    ("algo", "env_id", "train_freq"),
    [("mqf", "LandmarkCapture-2A2L-v0", 2), ("cqf", "LandmarkCapture-2A2L-v0", 1)],
)
@pytest.mark.parametrize("n_envs", [1, 2, 4])
def test_gradient_steps_per_env_step_do_not_depend_on_copies(algo, env_id, train_freq, n_envs):
    """Agents and central layouts: after the warm-up, one gradient step every ``train_freq`` env steps."""
    steps, starts = 240, 80
    hyperparams, _ = prepare(
        algo,
        env_id,
        [f"learning_starts:{starts}", "batch_size:16", f"n_envs:{n_envs}", f"train_freq:{train_freq}"],
        n_timesteps=steps,
    )
    hyperparams["policy_kwargs"] = "dict(net_arch=[8], n_action_samples=10)"
    venv = build_vec_env(algo, env_id, hyperparams, n_envs, 0)
    model = build_model(algo, hyperparams, venv, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.learn(steps * indices_per_copy(venv))
    env_steps = model.num_timesteps // indices_per_copy(venv)
    assert env_steps == steps
    assert model._n_updates == (steps - starts) // train_freq


def test_config_records_the_update_ratio_in_sb3_units(tmp_path):
    from test_progress import _train

    from sb3_mqf.zoo.run_folder import load_config

    options = ["--eval-freq", "300", "--eval-episodes", "1", "--no-progress", "--verbose", "0"]
    assert _train(tmp_path, 300, *options, hyperparams=["n_envs:4", "train_freq:2"]) == 0
    config = load_config(tmp_path / "mqf" / "LandmarkCapture-2A2L-v0_1")
    assert config["hyperparams"]["train_freq"] == 2
    assert config["sb3_updates"] == {"train_freq": [1, "step"], "gradient_steps": 2, "n_copies": 4}
