import os

import pytest
import torch

# Tests are small: one thread avoids oversubscribing the CI machine's two cores.
torch.set_num_threads(1)
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


@pytest.fixture(autouse=True)
def _seed_torch():
    torch.manual_seed(0)
