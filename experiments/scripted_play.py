"""Returns and captures of predator-prey under a scripted "push at the prey" play.

Every predator acts with the unit vector towards the prey as it sees it in its
own observation (the prey's relative position, observation columns 12-13), in
the environment's ``[-1, 1]^2`` action box. The script plays ``--episodes``
episodes of each scenario (50 steps each, seeded once at the first reset) and
prints, per scenario, the mean team return (per step the sum of the agents'
rewards times the env's ``team_return_weight``, summed over the episode), the
mean number of captures and of 3-predator captures per episode, each with a
95% normal interval (``mean +- 1.96 * std / sqrt(n)``).

This play needs no learning, so it compares the environment's dynamics and
reward timing with the reference implementation's under the same policy
(see ``docs/scenarios.md``, "Predator-prey").

Usage::

    OMP_NUM_THREADS=1 python experiments/scripted_play.py
    OMP_NUM_THREADS=1 python experiments/scripted_play.py --episodes 1000 --seed 0 \
        --env-ids PredatorPrey-ICPP-v0 PredatorPrey-SPP-v0
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sb3_mqf.envs import make_env

#: Columns of the prey's relative position in a predator's observation.
PREY_REL = slice(12, 14)


def push_at_prey(observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Unit vector from each predator towards the prey (zero when on top of it)."""
    actions = {}
    for agent, obs in observations.items():
        rel = np.asarray(obs[PREY_REL], dtype=np.float64)
        norm = float(np.linalg.norm(rel))
        direction = rel / norm if norm > 0.0 else np.zeros(2)
        actions[agent] = np.clip(direction, -1.0, 1.0).astype(np.float32)
    return actions


def play(env_id: str, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """Per-episode team return, captures and 3-predator captures of ``env_id``."""
    env = make_env(env_id)
    weight = float(env.team_return_weight)
    returns = np.zeros(episodes)
    captures = np.zeros(episodes)
    captures_3 = np.zeros(episodes)
    for episode in range(episodes):
        observations, _ = env.reset(seed=seed if episode == 0 else None)
        while env.agents:
            observations, rewards, _, _, infos = env.step(push_at_prey(observations))
            returns[episode] += weight * sum(rewards.values())
        metrics = next(iter(infos.values()))["episode_metrics"]
        captures[episode] = metrics["captures"]
        captures_3[episode] = metrics["captures_3"]
    env.close()
    return {"team return": returns, "captures": captures, "captures_3": captures_3}


def interval(values: np.ndarray) -> tuple[float, float]:
    """Mean and half-width of its 95% normal interval."""
    half = 1.96 * float(np.std(values, ddof=1)) / np.sqrt(len(values)) if len(values) > 1 else float("nan")
    return float(np.mean(values)), half


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-ids", nargs="+", default=["PredatorPrey-ICPP-v0", "PredatorPrey-SPP-v0"])
    args = parser.parse_args()

    print(f"{args.episodes} episodes per scenario, seed {args.seed}, every predator pushes at the prey\n")
    print("| env id | team return | captures / episode | 3-predator captures / episode | seconds |")
    print("|---|---|---|---|---|")
    for env_id in args.env_ids:
        start = time.perf_counter()
        results = play(env_id, args.episodes, args.seed)
        elapsed = time.perf_counter() - start
        cells = []
        for key, values in results.items():
            mean, half = interval(values)
            digits = 1 if key == "team return" else 2
            cells.append(f"{mean:.{digits}f} +- {half:.{digits}f}")
        print(f"| {env_id} | {' | '.join(cells)} | {elapsed:.0f} |", flush=True)


if __name__ == "__main__":
    main()
