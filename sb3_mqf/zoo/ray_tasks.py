"""Ray for the zoo's grids (``sb3-mqf sweep``, ``experiments/campaign.py``): joining or starting a
cluster, shipping the user's env modules to its workers, and running one task per run.

Ray is an optional dependency (``pip install 'sb3-mqf[distributed]'``), imported only when a grid starts.
"""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.errors import ZooError

__all__ = ["EXTRA", "check_address", "connect", "import_ray", "run_tasks", "user_modules"]

#: The optional dependency, as the error message names it.
EXTRA = "pip install 'sb3-mqf[distributed]'"


def import_ray(what: str = "sweep") -> Any:
    """``import ray``, or one line naming the extra that installs it.

    :raises ZooError: when Ray is not installed
    """
    try:
        import ray
    except ImportError:
        raise ZooError(f"{what} needs Ray, which is not installed: {EXTRA}") from None
    return ray


def user_modules(env_ids: list[str]) -> list[str]:
    """The files or package folders of the ``module:callable`` envs among ``env_ids`` that are not
    installed packages (not under a ``site-packages`` folder): what Ray must ship to its workers."""
    out = set()
    for env_id in env_ids:
        if ":" not in env_id:
            continue
        spec = importlib.util.find_spec(env_id.split(":", 1)[0].split(".", 1)[0])  # imports nothing
        if spec is None or not spec.origin or not spec.has_location:
            continue  # not importable here either: building the env names the problem
        origin = Path(spec.origin).resolve()
        if {"site-packages", "dist-packages"} & set(origin.parts):
            continue
        out.add(str(origin.parent if origin.name == "__init__.py" else origin))
    return sorted(out)


def check_address(address: str) -> None:
    """Refuse an address where nothing listens, in one line (Ray itself would retry for a while)."""
    if address in ("auto", "local") or "://" in address:
        return
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ZooError(f"--address {address}: expected HOST:PORT of a Ray head node (ray start --head)")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ZooError(
            f"--address {address}: no Ray cluster reachable there ({reason}); start its head node with "
            "`ray start --head`, or leave --address out to run on this machine"
        ) from None


def connect(
    ray: Any, address: str | None, num_cpus: int | None, modules: list[str], what: str = "sweep"
) -> bool:
    """Join the cluster at ``address`` or start a local Ray, shipping ``modules`` (see
    :func:`user_modules`) to its workers; ``True`` when this call started it. ``what`` names the
    command in its warning.

    A Ray already initialised in this process (an embedding program, the tests) is used as it is:
    Ray ships local modules only from ``ray.init``, so that program's ``runtime_env`` must hold them.
    """
    if ray.is_initialized():
        if modules:
            print(
                f"{what}: Ray was started by this program; its workers import {', '.join(modules)} only if "
                "its ray.init(runtime_env={'py_modules': [...]}) or PYTHONPATH holds them",
                file=sys.stderr,
            )
        return False
    if address is not None:
        check_address(address)
    kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": "WARNING"}
    if modules:
        kwargs["runtime_env"] = {"py_modules": modules}
    if address is None:  # "local": a new Ray, never one that `ray start` left running here
        kwargs["num_cpus"] = num_cpus
        # The runs keep this command's priority (`nice`): Ray's default lowers its workers' by 15,
        # which starves them behind any other process on the machine.
        os.environ.setdefault("RAY_worker_niceness", "0")
    try:
        ray.init(address=address or "local", **kwargs)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        where = f"--address {address}" if address is not None else "local Ray"
        raise ZooError(f"{where}: cannot connect ({text[:300]})") from None
    return True


def run_tasks(
    ray: Any, function: Any, calls: dict[Any, tuple[Any, ...]], max_retries: int
) -> Iterator[tuple[Any, dict[str, Any]]]:
    """``function(*calls[key])`` for every key as Ray tasks of one CPU each, submitted in the
    order given; yields ``(key, result)`` as each finishes. A task Ray gave up on (its worker died
    ``max_retries + 1`` times) yields ``code`` 1 and the error as ``message``."""
    task = ray.remote(function).options(
        num_cpus=1, max_retries=max_retries, retry_exceptions=False, name="sb3-mqf-run"
    )
    pending = {task.remote(*arguments): key for key, arguments in calls.items()}
    while pending:
        (ref,), _ = ray.wait(list(pending), num_returns=1)
        key = pending.pop(ref)
        try:
            result = ray.get(ref)
        except ray.exceptions.RayError as exc:
            line = " ".join(str(exc).split())[:300]
            result = {"code": 1, "message": f"{type(exc).__name__}: {line}", "status": None}
        yield key, result
