"""Model files: loading one as its algorithm, and reading its step counter without building it.

Checkpoints themselves, their rotation, history and the choice of the one to
resume from belong to the run folder: :class:`~sb3_mqf.zoo.run_folder.RunFolder`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sb3_mqf.zoo.errors import DamagedFileError, ZooError, one_line

__all__ = ["checkpoint_steps", "load_algorithm"]


def load_algorithm(cls: type, path: str | Path, advice: str = "", **kwargs: Any) -> Any:
    """``cls.load(path, **kwargs)``, with a damaged or foreign file as one :class:`DamagedFileError`.

    :param cls: the algorithm class
    :param path: the model file
    :param advice: what the user can do about a damaged file (for the message)
    """
    from sb3_mqf.common.utils import WrongAlgorithmError

    try:
        return cls.load(path, **kwargs)  # type: ignore[attr-defined]
    except (KeyboardInterrupt, MemoryError, ZooError):
        raise
    except WrongAlgorithmError as exc:
        raise ZooError(f"{exc}; the run's config.yml names another algorithm than its model's") from None
    except Exception as exc:  # SB3 raises AssertionError, ValueError, KeyError, BadZipFile, pickle errors...
        if "spaces do not match" in str(exc):  # an intact model, an env of other spaces
            raise ZooError(
                f"{path} was trained on an env of other spaces than the one the run's config.yml builds "
                f"({one_line(exc)}): the config names another env or other env_kwargs than the model's"
            ) from None
        raise DamagedFileError(path, one_line(exc), advice) from None


def checkpoint_steps(path: str | Path) -> int:
    """The SB3 step counter of a model file (reads and checks all of it, without building the model).

    :raises DamagedFileError: when the file cannot be read
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data, _, _ = load_from_zip_file(path, device="cpu", load_data=True)
        return int(data["num_timesteps"])  # type: ignore[index]
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, one_line(exc)) from None
