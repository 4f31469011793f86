"""``sb3-mqf evaluate --video / --gif / --render``: captioned frames of a trained run's episodes.

The MP4s and GIFs are read back with imageio; the live window runs on SDL's
``dummy`` driver, which needs no display.
"""

from __future__ import annotations

import sys
from pathlib import Path

import imageio
import numpy as np
import pytest
from test_faults import _fails
from test_zoo import TINY, TRAIN

from sb3_mqf.zoo.cli import build_parser, main
from sb3_mqf.zoo.evaluate import evaluate_episodes, record_episodes
from sb3_mqf.zoo.recording import BAND_COLOUR, LiveWindow, caption, draw_caption, video_path
from sb3_mqf.zoo.run_folder import load_config

EPISODE_STEPS = 50  # 2A2L episodes never end early
RENDER = 700  # the scenario's frames are 700 x 700
BAND = 26  # 700 // 28 = 25, one more for an even height
#: A tiny MQF run of 150 env steps (three 2A2L episodes), its video-making tests' model.
TINY_RUN = [
    *TRAIN,
    "-n",
    "150",
    "--seed",
    "0",
    "--eval-freq",
    "150",
    "--device",
    "cpu",
    "--hyperparams",
    *TINY,
]


def _read_video(path: Path) -> list[np.ndarray]:
    with imageio.get_reader(str(path), format="FFMPEG") as reader:
        return [np.asarray(frame) for frame in reader]


def test_caption_names_episode_step_and_team_reward():
    assert caption(1, 0, 0.0) == "episode 1   step 0   team reward 0.00"
    assert caption(3, 17, -12.345) == "episode 3   step 17   team reward -12.35"


def test_the_caption_is_drawn_in_a_band_above_the_untouched_render():
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 256, size=(RENDER, RENDER, 3), dtype=np.uint8)
    framed = draw_caption(raw, caption(1, 5, 2.5))
    assert framed.shape == (RENDER + BAND, RENDER, 3)
    assert np.array_equal(framed[BAND:], raw)  # the scene is all there
    band = framed[:BAND]
    assert (band < 100).all(axis=2).sum() > 100  # dark text on the grey band
    assert (band == BAND_COLOUR).all(axis=2).mean() > 0.5
    assert not np.array_equal(band, draw_caption(raw, caption(1, 6, 2.5))[:BAND])  # the numbers show
    odd = draw_caption(raw[:301, :301], "x")  # H.264 needs even sides
    assert odd.shape[0] % 2 == 0 and odd.shape[1] == 302
    assert np.array_equal(odd[-301:, :301], raw[:301, :301])


def test_video_writes_an_mp4_of_video_length_frames(run, capsys):
    argv = ["evaluate", str(run), "-n", "1", "--no-save", "--video", "--video-length", "120", "--fps", "10"]
    assert main([*argv, "--device", "cpu"]) == 0
    path = run / "videos" / f"mqf_{run.name}_final_seed0.mp4"
    assert f"wrote {path} (120 frames, {RENDER}x{RENDER + BAND}, 10 fps)" in capsys.readouterr().out
    with imageio.get_reader(str(path), format="FFMPEG") as reader:
        assert reader.get_meta_data()["fps"] == 10
    frames = _read_video(path)
    assert len(frames) == 120 and frames[0].shape == (RENDER + BAND, RENDER, 3)
    # The band of every frame carries its caption: frames 0 and 50 (each an episode's start) alike,
    # frame 1 (step 1) not; H.264 is lossy, so compare with a tolerance.
    assert np.abs(frames[0][:BAND].astype(int) - frames[EPISODE_STEPS][:BAND]).mean() < 20
    assert np.abs(frames[0][:BAND].astype(int) - frames[1][:BAND]).max() > 100


def test_video_folder_implies_video_and_names_the_model_and_protocol(run, tmp_path, capsys):
    folder = tmp_path / "clips"
    argv = ["evaluate", str(run), "-n", "1", "--no-save", "--stochastic", "--seed", "3"]
    assert main([*argv, "--load-best", "--video-folder", str(folder), "--device", "cpu"]) == 0
    path = folder / f"mqf_{run.name}_best_model_stochastic_seed3.mp4"
    assert path == video_path(run, load_config(run), "best_model.zip", "stochastic", 3, str(folder))
    assert len(_read_video(path)) == EPISODE_STEPS  # one episode by default


def test_captions_count_the_team_reward_the_episode_records(run):
    one = record_episodes(run, [], seed=0, device="cpu")
    assert [(e, s) for e, s, _ in one.captions] == [(1, s) for s in range(EPISODE_STEPS)]
    assert one.captions[0][2] == 0.0
    assert len(one.returns) == 1 and one.summed[0] == pytest.approx(one.returns[0], abs=1e-4)
    # The recorded episode is evaluate's first greedy test episode at the same seed.
    episodes, _ = evaluate_episodes(run, n_episodes=1, n_envs=1, seed=0, device="cpu")
    assert episodes["reward"][0] == pytest.approx(one.returns[0], abs=1e-4)

    longer = record_episodes(run, [], seed=0, n_frames=120, device="cpu")
    assert [e for e, _, _ in longer.captions] == [1] * 50 + [2] * 50 + [3] * 20
    assert [s for _, s, _ in longer.captions[48:53]] == [48, 49, 0, 1, 2]
    assert longer.captions[:EPISODE_STEPS] == one.captions
    assert len(longer.returns) == 2 and np.allclose(longer.summed, longer.returns, atol=1e-4)


def test_gif_frames_carry_the_caption_band(run):
    assert main(["evaluate", str(run), "-n", "1", "--no-save", "--gif", "ep.gif", "--device", "cpu"]) == 0
    frames = imageio.mimread("ep.gif")
    assert len(frames) == EPISODE_STEPS
    assert np.asarray(frames[0]).shape[:2] == (RENDER + BAND, RENDER)


def test_render_shows_the_frames_in_a_window(run, monkeypatch, capsys):
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    argv = ["evaluate", str(run), "-n", "1", "--no-save", "--render", "--video-length", "3", "--fps", "1000"]
    assert main([*argv, "--device", "cpu"]) == 0
    assert "showed 3 frames in a window" in capsys.readouterr().out
    assert not pygame.display.get_init()  # the window is closed again

    window = LiveWindow(fps=1000)
    try:
        frame = draw_caption(np.zeros((40, 60, 3), dtype=np.uint8), caption(1, 0, 0.0))
        assert window.add(frame)
        shown = pygame.surfarray.array3d(pygame.display.get_surface()).transpose(1, 0, 2)
        assert np.array_equal(shown, frame)
    finally:
        window.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="DISPLAY decides only on Linux")
def test_render_without_a_display_is_one_line_before_any_episode(run, monkeypatch, capsys):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    _fails(["evaluate", str(run), "-n", "1", "--render"], capsys, "no display", "--video")
    assert not (run / "final_evaluation.json").exists()


def test_no_render_is_the_default_and_turns_render_off():
    parse = build_parser().parse_args
    assert parse(["evaluate", "RUN"]).render is False
    assert parse(["evaluate", "RUN", "--no-render"]).render is False
    assert parse(["evaluate", "RUN", "--render", "--no-render"]).render is False


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--video", "--video-length", "0"], "--video-length must be >= 1"),
        (["--video-length", "10"], "--video-length 10 sets how long --video, --gif or --render play"),
        (["--video", "--fps", "0"], "--fps must be >= 1"),
        (["--video-folder", "afile"], "--video-folder afile is a file"),
        # /proc takes no new files, not even root's: refused before the test episodes are played
        (["--gif", "/proc/x.gif"], "--gif /proc/x.gif: cannot be written"),
        (["--gif", "out.png"], "--gif out.png: name a .gif file"),
        (["--video-folder", "/proc/videos"], "--video-folder /proc/videos: cannot be made"),
    ],
)
def test_bad_video_options_are_one_line(run, capsys, extra, message):
    Path("afile").write_text("")
    _fails(["evaluate", str(run), "-n", "1", *extra], capsys, message)
    assert not (run / "final_evaluation.json").exists() and not (run / "videos").exists()
