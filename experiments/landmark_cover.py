"""How the final models of landmark-capture runs end their episodes: covered or shared landmarks.

A landmark agent's reward is ``exp(-d**2 / 0.1)`` for a nearest-landmark
distance ``d <= 0.15``. Two agents touching on opposite sides of one landmark
(5A5L agents have size 0.15) each sit 0.15 from it and earn 0.80 a step, so
"two agents share a landmark" pays 1.6 where "one of them covers the empty
landmark" pays 2.0, and a team can settle there with success 0. This script
plays each run's final model greedily, as the final evaluation does (same
seed and copies), and counts at each episode's last step:

- ``success``: every landmark has a distinct agent within the success radius
  (0.10), the env's ``success``;
- ``covered 0.10`` / ``covered 0.15``: the mean number of landmarks with a
  distinct agent within 0.10 / within the reward's 0.15 (maximum matchings);
- ``shared``: the fraction of episodes that end with two or more agents
  within 0.15 of one landmark.

It needs the run folders with their models (``logs/reproduction/...``, which
``experiments/campaign.py`` writes) and a per-agent layout (MQF, IQF, not CQF).

Usage::

    OMP_NUM_THREADS=1 python experiments/landmark_cover.py \
        logs/reproduction/5a5l/iqf/iqf/*_* logs/reproduction/5a5l/mqf/mqf/*_*
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.common.evaluation import collect_episodes
from sb3_mqf.envs.landmark_capture import max_matching_size
from sb3_mqf.zoo.build import build_vec_env, env_layout
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.evaluate import load_model
from sb3_mqf.zoo.run_folder import load_config

#: The reward's capture threshold and the success radius (LandmarkCaptureScenario's defaults).
CAPTURE, SUCCESS = 0.15, 0.10
#: What :func:`cover` measures, in its table's column order.
NAMES = ("success", "covered 0.10", "covered 0.15", "shared")


def last_step_distances(terminal_obs: np.ndarray) -> np.ndarray:
    """Agent-to-landmark distances ``(n_agents, n_landmarks)`` from the agents' last observations."""
    relative = terminal_obs[:, 2:].reshape(len(terminal_obs), -1, 2)
    return np.linalg.norm(relative, axis=-1)


def cover(run: Path, episodes: int, seed: int, copies: int) -> dict[str, float]:
    """Success, covered landmarks and shared-landmark endings of ``run``'s final model."""
    config = load_config(run)
    layout = env_layout(config["algo"])
    if layout != "agents":
        raise ZooError(
            f"{run}: algo {config['algo']!r} has the {layout!r} layout; give runs of a per-agent one"
        )
    env = build_vec_env(config["algo"], config["env"], config["hyperparams"], copies, seed)
    ends: list[tuple[int, int, bool]] = []

    def record(infos: list[dict[str, Any]]) -> None:
        dist = last_step_distances(np.stack([info["terminal_observation"] for info in infos]))
        near = dist <= CAPTURE
        ends.append(
            (
                max_matching_size((dist <= SUCCESS).T),
                max_matching_size(near.T),
                bool((near.sum(axis=0) >= 2).any()),
            )
        )

    try:
        played = collect_episodes(load_model(run, config, env), env, episodes, on_episode=record)
    finally:
        env.close()
    means = np.array(ends, dtype=float).mean(axis=0)
    return dict(zip(NAMES, (played["success"].mean(), *means), strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders with a final model")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1000, help="the final evaluation's seed")
    parser.add_argument("--copies", type=int, default=10, help="the final evaluation's env copies")
    args = parser.parse_args()
    print("| run | " + " | ".join(NAMES) + " |")
    print("|---" * (len(NAMES) + 1) + "|")
    for run in args.runs:
        try:
            row = cover(run, args.episodes, args.seed, args.copies)
        except ZooError as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)
        print(f"| {run} | " + " | ".join(f"{row[n]:.2f}" for n in NAMES) + " |", flush=True)


if __name__ == "__main__":
    main()
