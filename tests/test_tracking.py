"""``train --track mlflow / wandb`` against the real libraries, and rl-zoo's ``callback`` YAML key."""

from __future__ import annotations

import importlib.util
import json
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from test_zoo import ENV
from test_zoo import TINY as ZOO_TINY
from test_zoo import TRAIN as ZOO_TRAIN

from sb3_mqf.zoo.build import prepare
from sb3_mqf.zoo.callbacks import check_callback_trust, make_callbacks
from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.hyperparams import CONFIG_DIR
from sb3_mqf.zoo.run_folder import RunFolder, load_config

RUN = Path("logs/mqf") / f"{ENV}_1"
TINY = [*ZOO_TINY, "learning_starts:100"]
TRAIN = [*ZOO_TRAIN, "--seed", "0", "--eval-episodes", "1", "--log-interval", "1"]
#: This module as the callback key names it (``module.Class``).
HERE = __name__


class CountingCallback(BaseCallback):
    """Counts its steps; every instance that trained is kept in :attr:`trained`."""

    trained: list[CountingCallback] = []

    def __init__(self, tag: str = "none"):
        super().__init__()
        self.tag = tag
        self.calls = 0

    def _on_training_start(self) -> None:
        CountingCallback.trained.append(self)

    def _on_step(self) -> bool:
        self.calls += 1
        return True


class NotACallback:
    pass


class _InterruptAt(BaseCallback):
    """Ctrl-C (``KeyboardInterrupt``) once SB3 has counted ``at`` timesteps."""

    def __init__(self, at: int):
        super().__init__()
        self.at = at

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt
        return True


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    for name in (
        "MLFLOW_TRACKING_URI",
        "MLFLOW_EXPERIMENT_NAME",
        "WANDB_DIR",
        "WANDB_PROJECT",
        "WANDB_ENTITY",
    ):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("WANDB_MODE", "offline")
    CountingCallback.trained.clear()


def _evaluations(run: Path) -> tuple[list[int], list[float]]:
    """The run's evaluations: env steps and mean team rewards, from ``evaluations.npz``."""
    sb3_steps, evaluations = RunFolder(run).read_evaluations(up_to=10**12)
    per_copy = load_config(run)["indices_per_copy"]
    return [s // per_copy for s in sb3_steps], [float(np.mean(e["reward"])) for e in evaluations]


def _mlflow_run(uri: str, run_id: str):
    import mlflow

    client = mlflow.MlflowClient(uri)
    return client, client.get_run(run_id)


def _history(client, run_id: str, key: str) -> list[tuple[int, float]]:
    return sorted((m.step, m.value) for m in client.get_metric_history(run_id, key))


def test_mlflow_file_store_in_the_run_folder_and_resume_continues_its_run(capsys):
    """The default store is ``<run>/mlruns``; a Ctrl-C ends the MLflow run KILLED, ``--resume`` logs on
    to the same run, by env steps, and the completed run has its config, scalars and final evaluation."""
    argv = [*TRAIN, "-n", "200", "--track", "mlflow", "--hyperparams", *TINY]
    assert main(argv, callbacks=[_InterruptAt(200)]) == 130  # at 100 env steps
    recorded = load_config(RUN)["tracking"]["mlflow"]
    assert recorded["tracking_uri"] is None and recorded["experiment"] == ENV
    uri = (RUN / "mlruns").resolve().as_uri()
    client, tracked = _mlflow_run(uri, recorded["run_id"])
    assert tracked.info.status == "KILLED" and tracked.info.run_name == f"{ENV}__mqf__0__1"

    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:  # a resumed run logs where it did: no other store
        main(["train", "--resume", str(RUN), "--tracking-uri", "elsewhere"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and len(err.strip().splitlines()) == 1
    assert "its config.yml tracks mlflow" in err and "leave --tracking-uri out" in err

    assert main(["train", "--resume", str(RUN), "--verbose", "0"]) == 0
    config = load_config(RUN)
    assert config["tracking"]["mlflow"]["run_id"] == recorded["run_id"]  # the same tracked run
    client, tracked = _mlflow_run(uri, recorded["run_id"])
    assert tracked.info.status == "FINISHED"
    params = tracked.data.params
    assert (params["algo"], params["env"], params["seed"]) == ("mqf", ENV, "0")
    assert params["hyperparams.learning_starts"] == "100" and params["hyperparams.batch_size"] == "32"
    assert params["hyperparams.n_timesteps"] == "200" and params["timesteps.env_steps.eval_freq"] == "100"
    assert tracked.data.tags["command"].startswith("sb3-mqf train")

    steps, rewards = _evaluations(RUN)
    assert steps == [100, 200]
    logged = _history(client, tracked.info.run_id, "eval/mean_reward")
    assert [step for step, _ in logged] == steps and [v for _, v in logged] == pytest.approx(rewards)
    assert tracked.data.metrics["final/mean_reward"] == pytest.approx(rewards[-1])
    assert tracked.data.metrics["final/n_episodes"] == 1
    losses = _history(client, tracked.info.run_id, "train/loss")  # SB3's own scalars, by env steps
    assert losses and all(100 <= step <= 200 for step, _ in losses)
    # SB3 counts 2 timesteps per env step here (one per agent); the trackers count env steps.
    counted = _history(client, tracked.info.run_id, "time/total_timesteps")
    assert counted[-1][0] > 100 and all(value == 2 * step for step, value in counted)  # also after resume


def _wandb_records(path: Path):
    """The protobuf records of a ``.wandb`` file (the LevelDB log format W&B writes: 7-byte header
    ``:W&B`` + magic + version, then 32 KiB blocks of chunks with a checksum, length and type)."""
    from wandb.proto import wandb_internal_pb2

    data = path.read_bytes()
    assert data[:4] == b":W&B"
    pos, block, parts = 7, 32768, b""
    while pos + 7 <= len(data):
        room = block - pos % block
        if room < 7:  # a block's tail too short for a header is padding
            pos += room
            continue
        _checksum, length, kind = struct.unpack("<IHB", data[pos : pos + 7])
        parts += data[pos + 7 : pos + 7 + length]
        pos += 7 + length
        if kind in (1, 4):  # a full record, or the last chunk of one
            record = wandb_internal_pb2.Record()
            record.ParseFromString(parts)
            parts = b""
            yield record


def _items(updates) -> dict[str, object]:
    return {"/".join(u.nested_key) or u.key: json.loads(u.value_json) for u in updates}


def test_wandb_offline_and_mlflow_at_a_tracking_uri_in_one_run():
    """Both trackers at once: W&B writes an offline run under the run folder holding the config, the
    history by env steps and the final evaluation in its summary; MLflow writes to ``--tracking-uri``."""
    argv = [*TRAIN, "-n", "200", "--track", "mlflow", "wandb", "--tracking-uri", "store"]
    assert main([*argv, "--wandb-project-name", "tests", "--hyperparams", *TINY]) == 0
    tracking = load_config(RUN)["tracking"]
    assert tracking["mlflow"]["tracking_uri"] == Path("store").resolve().as_uri()  # absolute, for --resume
    _client, tracked = _mlflow_run(tracking["mlflow"]["tracking_uri"], tracking["mlflow"]["run_id"])
    assert tracked.info.status == "FINISHED" and not (RUN / "mlruns").exists()

    assert tracking["wandb"]["project"] == "tests" and tracking["wandb"]["entity"] is None
    (path,) = (RUN / "wandb").glob(f"offline-run-*-{tracking['wandb']['run_id']}/run-*.wandb")
    config, history, summary, exit_code, project = {}, [], {}, None, None
    for record in _wandb_records(path):
        kind = record.WhichOneof("record_type")
        if kind == "run":
            project = record.run.project
            config.update(_items(record.run.config.update))
        elif kind == "config":
            config.update(_items(record.config.update))
        elif kind == "history":
            history.append(_items(record.history.item))
        elif kind == "summary":
            summary.update(_items(record.summary.update))
        elif kind == "exit":
            exit_code = record.exit.exit_code
    assert project == "tests" and exit_code == 0
    assert (config["algo"], config["env"], config["seed"]) == ("mqf", ENV, 0)
    assert config["hyperparams"]["learning_starts"] == 100 and config["hyperparams"]["batch_size"] == 32
    steps, rewards = _evaluations(RUN)
    logged = [(row["env_steps"], row["eval/mean_reward"]) for row in history if "eval/mean_reward" in row]
    assert [step for step, _ in logged] == steps and [v for _, v in logged] == pytest.approx(rewards)
    assert any("train/loss" in row for row in history)
    assert summary["final/mean_reward"] == pytest.approx(rewards[-1]) and summary["final/env_steps"] == 200


def test_callback_key_trains_user_callbacks_and_a_resume_needs_trust_env(capsys):
    entry = yaml.safe_load((CONFIG_DIR / "mqf.yml").read_text())[ENV]
    entry["callback"] = [f"{HERE}.CountingCallback", {f"{HERE}.CountingCallback": {"tag": "b"}}]
    conf = Path("mine.yml")
    conf.write_text(yaml.safe_dump({ENV: entry}))
    assert main([*TRAIN, "-n", "200", "--conf-file", str(conf), "--hyperparams", *TINY]) == 0
    assert [(c.tag, c.calls) for c in CountingCallback.trained] == [("none", 200), ("b", 200)]  # env steps
    assert load_config(RUN)["hyperparams"]["callback"] == entry["callback"]

    # From a run folder the class path is data: importing it needs --trust-env, and nothing is written.
    before = (RUN / "config.yml").read_text()
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["train", "--resume", str(RUN), "-n", "300", "--verbose", "0"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and len(err.strip().splitlines()) == 1
    assert f"names the callback '{HERE}.CountingCallback'" in err and "--trust-env" in err
    assert (RUN / "config.yml").read_text() == before

    CountingCallback.trained.clear()
    assert main(["train", "--resume", str(RUN), "-n", "300", "--trust-env", "--verbose", "0"]) == 0
    assert [(c.tag, c.calls) for c in CountingCallback.trained] == [("none", 100), ("b", 100)]


def test_a_callback_that_ends_training_leaves_a_resumable_stopped_run():
    """SB3's ``StopTrainingOnMaxEpisodes`` (trusted: no --trust-env on resume) ends the run early: it is
    ``stopped``, not ``complete``, with its checkpoint."""
    stop = "callback:{'stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes': {'max_episodes': 1}}"
    assert main([*TRAIN, "-n", "200", "--hyperparams", *TINY, stop]) == 0
    config = load_config(RUN)
    assert config["status"] == "stopped" and config["stopped_by"].startswith("a callback ended training at")
    assert (RUN / "checkpoint.zip").is_file()
    check_callback_trust(config["hyperparams"]["callback"], RUN, trusted=False)


def test_callback_forms_of_the_hyperparams_flag():
    hyperparams, _ = prepare("mqf", ENV, [*TINY, f"callback:{{'{HERE}.CountingCallback': {{'tag': 'c'}}}}"])
    (callback,) = make_callbacks(hyperparams["callback"])
    assert isinstance(callback, CountingCallback) and callback.tag == "c"
    hyperparams, _ = prepare("mqf", ENV, [f"callback:{HERE}.CountingCallback"])
    assert [c.tag for c in make_callbacks(hyperparams["callback"])] == ["none"]
    assert make_callbacks(None) == []


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--track", "neptune"], "argument --track: invalid choice: 'neptune'"),
        (["--tracking-uri", "store"], "--tracking-uri store sets mlflow tracking; add --track mlflow"),
        (
            ["--track", "mlflow", "--wandb-entity", "me"],
            "--wandb-entity me sets wandb tracking; add --track wandb",
        ),
        (
            ["--hyperparams", "callback:nowhere.Callback"],
            "callback 'nowhere.Callback': no module named 'nowhere'",
        ),
        (["--hyperparams", "callback:Callback"], "callback 'Callback': expected a class path module.Class"),
        (
            ["--hyperparams", f"callback:{HERE}.NotACallback"],
            f"{HERE}.NotACallback is a type, not a subclass of SB3's BaseCallback",
        ),
        (
            ["--hyperparams", f"callback:{{'{HERE}.CountingCallback': {{'nope': 1}}}}"],
            f"callback '{HERE}.CountingCallback' with arguments {{'nope': 1}}: TypeError",
        ),
        (
            ["--hyperparams", f"callback:{{'{HERE}.CountingCallback': 1}}"],
            "its arguments must be a mapping {argument: value}, got 1",
        ),
        (["--hyperparams", "callback:[1]"], "callback 1: expected a class path module.Class"),
    ],
)
def test_bad_tracking_and_callback_values_exit_with_one_line(extra, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*TRAIN, "-n", "200", *extra])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not Path("logs").exists()  # refused before any folder exists


@pytest.mark.parametrize("tracker", ["mlflow", "wandb"])
def test_a_missing_tracker_library_is_one_line(tracker, monkeypatch, capsys):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == tracker else real(name, *a)
    )
    with pytest.raises(SystemExit) as exc:
        main([*TRAIN, "-n", "200", "--track", tracker, "--hyperparams", *TINY])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1
    assert (
        f"--track {tracker} needs the {tracker} package, which is not installed: pip install sb3-mqf[track]"
        in err
    )
    assert not Path("logs").exists()


def test_the_track_extra_is_in_the_dev_extra():
    """``bash scripts/setup.sh`` installs ``.[dev]``: --track and these tests must work after it."""
    tomllib = pytest.importorskip("tomllib")
    root = Path(__file__).resolve().parents[1]
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert set(extras["track"]) <= set(extras["dev"])
    assert {req.split(">")[0] for req in extras["track"]} == {"mlflow-skinny", "wandb"}
