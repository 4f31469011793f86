"""The monitor files of a run: its training episodes, written as they end and trimmed on resume.

:class:`MonitorCallback` writes ``<copy>.monitor.csv`` in SB3's format, each
episode with the step at which it ended, so that a resumed run can drop the
rows logged after its checkpoint (:func:`trim_monitors`).
"""

from __future__ import annotations

import csv
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

from stable_baselines3.common.callbacks import BaseCallback

from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.common.vec_env.parallel_env import EPISODE_KEYS
from sb3_mqf.zoo.errors import DamagedFileError, one_line
from sb3_mqf.zoo.files import atomic_write
from sb3_mqf.zoo.run_folder import RunFolder

__all__ = ["MONITOR_STEPS", "MonitorCallback", "read_monitors", "trim_monitors"]

#: Columns a monitor row has after SB3's ``r``, ``l``, ``t``: the step counters when the episode ended.
MONITOR_STEPS = ("timesteps", "sb3_timesteps")

_MONITOR_RE = re.compile(r"^(\d+)\.monitor\.csv$")
_ADVICE = "restore its first two lines, or move the file out of the run folder (its episodes are then lost)"


def read_monitors(run: RunFolder) -> list[tuple[Path, list[str]]]:
    """Each monitor file of a run with its lines.

    :raises DamagedFileError: a monitor file that is not text, or lacks the ``#`` header line and the
        column line of SB3's format: nothing may rewrite it (a new file would wipe its history)
    """
    out = []
    for path in sorted(run.path.iterdir()):
        if _MONITOR_RE.match(path.name) is None or not path.is_file():
            continue
        try:
            lines = path.read_text().splitlines(keepends=True)
        except UnicodeDecodeError as exc:
            raise DamagedFileError(path, one_line(exc), _ADVICE) from None
        if not lines:  # created, nothing written yet: nothing to keep
            continue
        if len(lines) < 2 or not lines[0].startswith("#") or "r" not in next(csv.reader([lines[1]])):
            raise DamagedFileError(path, "no '#' header line and column line of a monitor file", _ADVICE)
        out.append((path, lines))
    return out


def trim_monitors(run: RunFolder, up_to: int) -> dict[int, tuple[float, list[str]]]:
    """Drop the monitor rows of episodes that ended after SB3 timestep ``up_to``.

    A resumed run continues from its checkpoint; episodes a killed run logged
    after it are played again, so their rows go (as evaluations after the
    checkpoint do). Rows are matched by their ``sb3_timesteps`` column; files
    written before it existed are kept as they are, except a half-written
    last line.

    :return: per env copy, the time ``t`` of its last kept row (0 if none) and the file's columns
    """
    out: dict[int, tuple[float, list[str]]] = {}
    for path, lines in read_monitors(run):
        match = _MONITOR_RE.match(path.name)
        assert match is not None
        columns = next(csv.reader([lines[1]]))
        steps = columns.index("sb3_timesteps") if "sb3_timesteps" in columns else None
        kept: list[str] = []
        last_t = 0.0
        for line in lines[2:]:
            row = next(csv.reader([line]), [])
            try:
                if len(row) != len(columns) or not line.endswith("\n"):
                    raise ValueError("half-written row")
                if steps is not None and float(row[steps]) > up_to:
                    continue
                last_t = float(row[columns.index("t")])
            except ValueError:
                continue
            kept.append(line)
        if len(kept) != len(lines) - 2:
            text = "".join(lines[:2] + kept)
            # cast: mypy infers no type for a lambda with a default argument
            atomic_write(path, cast(Callable[[Path], Any], lambda tmp, text=text: tmp.write_text(text)))
        out[int(match.group(1))] = (last_t, columns)
    return out


class MonitorCallback(BaseCallback):
    """SB3-format ``<copy>.monitor.csv`` of the training episodes, with the scenario metrics as columns.

    The layouts put each copy's episode record (team return ``r``, length
    ``l``, time ``t`` and the metrics) into ``info["episode"]`` of the copy's
    first VecEnv index; this callback writes those records with SB3's
    ``ResultsWriter``, so ``stable_baselines3.common.monitor.load_results``
    reads the files. It serves every layout in one way, and adds the metric
    columns that the layouts' own ``monitor_dir`` files do not have, and the
    steps at the episode's end (``timesteps`` in environment steps,
    ``sb3_timesteps``).

    :param run: the run folder
    :param env_id: written in the files' headers
    :param resumed: per env copy, the last time ``t`` and the columns of the file to append to
        (:func:`trim_monitors`); ``None`` starts the files anew. Appended rows
        continue the time column from that ``t``, so it does not jump back.
    """

    def __init__(
        self,
        run: RunFolder,
        env_id: str,
        resumed: dict[int, tuple[float, list[str]]] | None = None,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        self.run = run
        self.env_id = env_id
        self.resumed = dict(resumed or {})
        self._writers: dict[int, tuple[Any, tuple[str, ...], float]] = {}

    def _writer(self, copy: int, keys: tuple[str, ...]) -> tuple[Any, tuple[str, ...], float]:
        from stable_baselines3.common.monitor import ResultsWriter

        if copy not in self._writers:
            path = self.run.monitor(copy)
            t_offset, columns = self.resumed.get(copy, (0.0, None))
            append = columns is not None and path.exists()
            if append:
                columns = cast(list[str], columns)  # not None, as append says
                keys = tuple(c for c in columns if c not in EPISODE_KEYS)  # the file's own columns
            writer = ResultsWriter(
                str(path), header={"env_id": self.env_id}, extra_keys=keys, override_existing=not append
            )
            self._writers[copy] = (writer, keys, t_offset if append else 0.0)
        return self._writers[copy]

    def _on_step(self) -> bool:
        per_copy = indices_per_copy(self.training_env)
        infos = self.locals.get("infos", [])
        for copy in range(len(infos) // per_copy):
            episode = infos[copy * per_copy].get("episode")
            if episode is not None:
                metrics = tuple(sorted(k for k in episode if k not in EPISODE_KEYS))
                writer, keys, t_offset = self._writer(copy, (*MONITOR_STEPS, *metrics))
                row = {
                    **episode,
                    "t": round(float(episode["t"]) + t_offset, 6),
                    "timesteps": self.num_timesteps // per_copy,
                    "sb3_timesteps": self.num_timesteps,
                }
                writer.write_row({k: row.get(k, "") for k in (*EPISODE_KEYS, *keys)})
        return True

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        """Close the files (also after an interrupted ``learn``, which skips ``_on_training_end``)."""
        for writer, _, _ in self._writers.values():
            writer.close()
        self._writers.clear()
