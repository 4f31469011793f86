"""Where one gradient step of a zoo run goes, by torch operator, and how far it is from the CPU's floor.

Why: on the landmark scenarios a campaign cell is almost all gradient steps (one per env step), so
the step's operators bound what any throughput lever can buy. The model is built as ``sb3-mqf
train`` builds it (the zoo's YAML entry, its env and sizes); the replay buffer is filled with a
short greedy/random warm-up first (its contents do not change the step's cost). Printed: ms per
gradient step (median of ``--repeats`` timings of ``--steps`` steps), torch.profiler's operator
table, the single-thread GFLOP/s of one layer's matmul at the step's shape, and the cost of the
activation (``tanh``) against ``sigmoid`` on a hidden layer's output.

Run::

    OMP_NUM_THREADS=1 nice .venv/bin/python benchmarks/profile_train_step.py \\
        --algo mqf_authors --env LandmarkCapture-5A5L-v0
"""

from __future__ import annotations

import argparse
import warnings

import torch as th
from bench_action_eval import timeit  # benchmarks/ is on the path of a script run from it
from torch.profiler import ProfilerActivity, profile

from sb3_mqf.zoo.build import build_model, build_vec_env, prepare

warnings.filterwarnings("ignore", message="learning_starts=")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="mqf_authors")
    parser.add_argument("--env", default="LandmarkCapture-5A5L-v0")
    parser.add_argument("--warmup", type=int, default=600, help="env steps filling the buffer first")
    parser.add_argument("--steps", type=int, default=10, help="gradient steps per timing")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    th.set_num_threads(1)
    hyperparams, _ = prepare(args.algo, args.env, [f"learning_starts:{args.warmup}"])
    venv = build_vec_env(args.algo, args.env, hyperparams, 1, 0)
    model = build_model(args.algo, hyperparams, venv, 0)
    model.learn((args.warmup + 1) * venv.num_envs)

    def step() -> None:
        model.train(args.steps, model.batch_size)

    per_step = timeit(step, args.repeats, warmup=1)[0] / args.steps
    print(f"{args.algo} on {args.env}: {1e3 * per_step:.1f} ms per gradient step (batch {model.batch_size})")
    with profile(activities=[ProfilerActivity.CPU]) as profiler:
        step()
    print(profiler.key_averages().table(sort_by="self_cpu_time_total", row_limit=12))

    agents = int(getattr(venv, "n_agents", 1))
    width = 256
    a, b = th.randn(agents, model.batch_size, width), th.randn(agents, width, width)
    matmul = timeit(lambda: th.bmm(a, b), 50)[0]
    print(f"bmm {tuple(a.shape)} x {tuple(b.shape)}: {2 * a.numel() * width / matmul / 1e9:.1f} GFLOP/s")
    tanh, sigmoid = timeit(lambda: th.tanh(a), 50)[0], timeit(lambda: th.sigmoid(a), 50)[0]
    print(
        f"tanh on {tuple(a.shape)}: {1e3 * tanh:.2f} ms; sigmoid {1e3 * sigmoid:.2f} ms; "
        f"bmm {1e3 * matmul:.2f} ms"
    )


if __name__ == "__main__":
    main()
