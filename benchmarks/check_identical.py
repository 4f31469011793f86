"""Fingerprints of short training runs: a change meant to be bit-identical must print the same lines.

Why: a speed-up of acting, the env adapters or the gradient step should leave every trained
weight as it was (the committed campaign runs stay reproducible). Each run is built as
``sb3-mqf train`` builds it (its YAML entry, a short budget, an early start of learning) and
trained from a fixed seed; the line is a hash of every parameter of the trained policy.

Run it once with the code before the change and once after, and compare::

    OMP_NUM_THREADS=1 python benchmarks/check_identical.py > before.txt   # old checkout or install
    OMP_NUM_THREADS=1 python benchmarks/check_identical.py > after.txt
    diff before.txt after.txt
"""

from __future__ import annotations

import argparse
import hashlib
import warnings

import torch as th

from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.zoo.build import build_model, build_vec_env, prepare

warnings.filterwarnings("ignore", message="learning_starts=")

#: algo, env id, env steps, learning starts: every layout, mixer path and policy family once.
RUNS = (
    ("mqf", "LandmarkCapture-2A2L-v0", 1200, 400),
    ("mqf_authors", "MultiWalkerLegs-2A1W-v0", 1500, 500),
    ("iqf", "PredatorPrey-ICPP-v0", 800, 300),
    ("cqf", "LandmarkCapture-2A2L-v0", 800, 300),
    ("maddpg", "LandmarkCapture-2A2L-v0", 800, 300),
)


def fingerprint(algo: str, env_id: str, steps: int, learning_starts: int, n_envs: int, seed: int) -> str:
    """Hash of the policy's parameters after ``steps`` env steps of training from ``seed``."""
    hyperparams, _ = prepare(
        algo, env_id, [f"learning_starts:{learning_starts}", f"n_envs:{n_envs}"], n_timesteps=steps
    )
    venv = build_vec_env(algo, env_id, hyperparams, n_envs, seed)
    model = build_model(algo, hyperparams, venv, seed)
    model.learn(steps * indices_per_copy(venv))
    weights = b"".join(p.detach().cpu().numpy().tobytes() for p in model.policy.parameters())
    return hashlib.sha256(weights).hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-envs", type=int, default=1, help="env copies of every run")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    th.set_num_threads(1)
    for algo, env_id, steps, starts in RUNS:
        print(algo, env_id, fingerprint(algo, env_id, steps, starts, args.n_envs, args.seed), flush=True)


if __name__ == "__main__":
    main()
