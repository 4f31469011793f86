import os
import secrets
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
import torch

# Tests are small: one thread avoids oversubscribing the CI machine's two cores.
torch.set_num_threads(1)
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
# The scripts of experiments/ (not a package) import as modules: `import campaign`.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))


@pytest.fixture(autouse=True)
def _seed_torch():
    torch.manual_seed(0)


@pytest.fixture(scope="module")
def trained(tmp_path_factory, request) -> Path:
    """One tiny complete run of the test module's ``TINY_RUN`` (``sb3-mqf train`` arguments), trained
    once per module; tests that write to it take a copy (``run``)."""
    from sb3_mqf.zoo.cli import main

    argv = request.module.TINY_RUN
    logs = tmp_path_factory.mktemp("logs")
    assert main([*argv, "-f", str(logs)]) == 0
    return logs / argv[argv.index("--algo") + 1] / f"{argv[argv.index('--env') + 1]}_1"


@pytest.fixture
def run(trained, tmp_path, monkeypatch) -> Path:
    """A copy of ``trained`` under this test's folder, which is also the working directory."""
    copy = tmp_path / "logs" / trained.parent.name / trained.name
    shutil.copytree(trained, copy)
    monkeypatch.chdir(tmp_path)
    return copy


@pytest.fixture(scope="session")
def ray_environment():
    """Ray on loopback only, with one auth token for the whole session (Ray keeps the first token a
    process used, so a second one would lock later tests out), nothing written to ~/.ray, no usage
    stats, and workers at the tests' priority rather than 15 below it."""
    import ray  # the dev install has it (scripts/setup.sh: [dev,distributed])

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAY_USAGE_STATS_ENABLED", "0")
        mp.setenv("RAY_worker_niceness", "0")
        mp.setenv("RAY_AUTH_TOKEN", secrets.token_hex(32))
        # 127.0.0.1 stays 127.0.0.1 (Ray replaces it by the host's address, where nothing listens):
        # the variable for the head node's processes, the constant it set for this process's Ray.
        mp.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        mp.setattr(ray._private.ray_constants, "ENABLE_RAY_CLUSTER", False)
        yield


@pytest.fixture
def local_ray(ray_environment):
    """A local Ray of 2 CPUs in the session's Ray environment, with a short folder for its sockets
    (their paths must stay under 108 characters)."""
    import ray

    temp = Path(tempfile.mkdtemp(prefix="sbr", dir="/tmp"))
    ray.init(
        num_cpus=2,
        object_store_memory=80 * 2**20,
        include_dashboard=False,
        log_to_driver=False,
        _temp_dir=str(temp),
    )
    yield
    ray.shutdown()
    shutil.rmtree(temp, ignore_errors=True)
