"""Watching a trained policy: captioned frames of its episodes as a GIF, an MP4 or a live window.

``sb3-mqf evaluate --gif / --video / --render`` play episodes on one env copy
(:func:`play`), draw each ``render_mode="rgb_array"`` frame below a band that
names the episode, the env step within it and the team reward so far
(:func:`caption`, :func:`draw_caption`), and hand the frames to sinks: a GIF
(imageio), an H.264 MP4 (imageio's ffmpeg plugin, ``imageio-ffmpeg``) or a
pygame window. The window shows the same rgb frames rather than the env's own
``render_mode="human"``, so every env that draws frames can be watched, with
the caption, whether or not it has a human mode. The flags of ``evaluate`` that ask for
them (:func:`add_recording_arguments`) are checked before any episode is played
(:func:`check_recording`); :func:`record` turns them into sinks (the MP4 named by
:func:`video_path`), has them played into and says what each one got.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.run_folder import model_file

__all__ = [
    "BAND_COLOUR",
    "VIDEO_FOLDER",
    "GifSink",
    "LiveWindow",
    "Playback",
    "Sink",
    "VideoSink",
    "add_recording_arguments",
    "caption",
    "check_display",
    "check_recording",
    "check_video",
    "draw_caption",
    "play",
    "record",
    "video_path",
]

#: The caption band's background: grey, to stand apart from the scenarios' white scenes.
BAND_COLOUR = (225, 225, 225)
#: The folder of a run that ``--video`` writes to when ``--video-folder`` is not given.
VIDEO_FOLDER = "videos"
#: SDL video drivers that show nothing: accepted only when SDL_VIDEODRIVER names them.
_HEADLESS_DRIVERS = ("offscreen", "dummy")


def caption(episode: int, step: int, team_reward: float) -> str:
    """The text drawn on a frame: the episode (from 1), the env step within it and the team reward so far."""
    return f"episode {episode}   step {step}   team reward {team_reward:.2f}"


def draw_caption(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` below a light grey band holding ``text`` in black, padded to even sides (white).

    The band is added above the render rather than drawn over it, so no part of
    the scene is hidden; the even sides are what H.264's 4:2:0 video needs (imageio
    would otherwise rescale the frame).
    """
    from PIL import Image, ImageDraw, ImageFont

    height, width = frame.shape[:2]
    band = max(16, width // 28)
    band += (height + band) % 2
    canvas = np.full((height + band, width + width % 2, 3), 255, dtype=np.uint8)
    canvas[:band] = BAND_COLOUR
    canvas[band:, :width] = frame[..., :3]
    image = Image.fromarray(canvas)
    try:
        font: Any = ImageFont.load_default(size=int(band * 0.7))
    except (TypeError, OSError):  # a Pillow without FreeType: its fixed bitmap font
        font = ImageFont.load_default()
    ImageDraw.Draw(image).text((band // 3, band // 2), text, fill=(0, 0, 0), font=font, anchor="lm")
    return np.asarray(image)


class Sink(Protocol):
    """Where frames go; ``add`` returns False to stop the playback (a closed window); ``close(False)``
    after a failure leaves no half-written file."""

    def add(self, frame: np.ndarray) -> bool: ...

    def close(self, complete: bool = True) -> None: ...


class GifSink:
    """An animated GIF of the frames, written at :meth:`close` (imageio's Pillow plugin)."""

    def __init__(self, path: str | Path, fps: int):
        self.path, self.fps = Path(path), fps
        self.frames: list[np.ndarray] = []

    def add(self, frame: np.ndarray) -> bool:
        self.frames.append(frame)
        return True

    def close(self, complete: bool = True) -> None:
        if not complete:
            return
        import imageio

        self.path.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(str(self.path), self.frames, duration=1000.0 / self.fps, loop=0)


def check_video() -> None:
    """:raises ZooError: when imageio's ffmpeg plugin (the ``imageio-ffmpeg`` package) is missing"""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        raise ZooError(
            f"--video writes MP4 through imageio-ffmpeg, which is not usable here ({exc}); "
            "pip install imageio-ffmpeg (a dependency of sb3-mqf), or write a --gif instead"
        ) from None


class VideoSink:
    """An H.264 MP4 of the frames, streamed to ffmpeg as they come (so a long video is not held in memory)."""

    def __init__(self, path: str | Path, fps: int):
        self.path, self.fps = Path(path), fps
        self._writer: Any = None
        self.n_frames = 0

    def add(self, frame: np.ndarray) -> bool:
        if self._writer is None:
            import imageio

            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = imageio.get_writer(
                str(self.path), format="FFMPEG", fps=self.fps, codec="libx264", macro_block_size=1
            )
        self._writer.append_data(frame)
        self.n_frames += 1
        return True

    def close(self, complete: bool = True) -> None:
        if self._writer is not None:
            self._writer.close()
            if not complete:
                self.path.unlink(missing_ok=True)


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


def check_display() -> None:
    """Open pygame's display, or say in one line that there is none.

    On Linux without ``DISPLAY`` or ``WAYLAND_DISPLAY`` SDL falls back to its
    ``offscreen`` driver, which shows nothing: that is refused too, unless
    ``SDL_VIDEODRIVER`` asks for such a driver (as tests and CI do).

    :raises ZooError: no display
    """
    requested = os.environ.get("SDL_VIDEODRIVER", "")
    advice = (
        "--render opens a window and needs a display; on a headless machine write a --video or --gif "
        "instead (or set SDL_VIDEODRIVER=dummy to play without showing)"
    )
    if (
        sys.platform.startswith("linux")
        and not requested
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    ):
        raise ZooError(f"no display (DISPLAY and WAYLAND_DISPLAY are unset): {advice}")
    pygame = _pygame()
    try:
        pygame.display.init()
    except pygame.error as exc:
        raise ZooError(f"no display ({exc}): {advice}") from None
    driver = pygame.display.get_driver()
    if driver in _HEADLESS_DRIVERS and driver not in requested:
        pygame.display.quit()
        raise ZooError(f"no display (SDL found only its {driver!r} driver): {advice}")


class LiveWindow:
    """A pygame window that shows each frame at ``fps``; closing it stops the playback."""

    def __init__(self, fps: int, title: str = "sb3-mqf evaluate"):
        check_display()
        self.pygame = _pygame()
        self.fps, self.title = fps, title
        self.screen: Any = None
        self.clock = self.pygame.time.Clock()

    def add(self, frame: np.ndarray) -> bool:
        pygame = self.pygame
        height, width = frame.shape[:2]
        if self.screen is None or self.screen.get_size() != (width, height):
            self.screen = pygame.display.set_mode((width, height))
            pygame.display.set_caption(self.title)
        pygame.surfarray.blit_array(self.screen, np.ascontiguousarray(frame.transpose(1, 0, 2)))
        pygame.display.flip()
        self.clock.tick(self.fps)
        return not any(event.type == pygame.QUIT for event in pygame.event.get())

    def close(self, complete: bool = True) -> None:
        self.pygame.display.quit()


@dataclass
class Playback:
    """What :func:`play` showed: one ``(episode, step, team reward so far)`` per frame, and per finished
    episode the team return the env recorded (``info["episode"]["r"]``) beside the captions' own sum."""

    captions: list[tuple[int, int, float]] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)
    summed: list[float] = field(default_factory=list)
    size: tuple[int, int] = (0, 0)


def _render(env: Any) -> np.ndarray:
    return np.asarray(env.env_method("render", indices=[0])[0])


def play(
    model: Any,
    env: Any,
    sinks: list[Sink],
    n_frames: int | None = None,
    deterministic: bool = True,
) -> Playback:
    """Play on copy 0 of ``env`` and send each captioned frame to every sink.

    A frame shows the state after ``step`` env steps of the episode, with the team
    reward of those steps (``team_return_weight`` times the sum over the copy's
    agents, as the episode record counts it). With ``n_frames`` None it stops at
    the episode's end: the VecEnv has then already reset, so the final state is not
    drawn; with ``n_frames`` it plays on into the next episodes, whose first frame
    is that reset. The caller closes the sinks (``close(False)`` after a failure).
    """
    from sb3_mqf.common.utils import indices_per_copy

    per_copy = indices_per_copy(env)
    weight = float(getattr(env, "team_return_weight", 1.0))
    out = Playback()
    episode, step, total = 1, 0, 0.0
    obs = env.reset()
    while True:
        frame = draw_caption(_render(env), caption(episode, step, total))
        out.captions.append((episode, step, total))
        out.size = (frame.shape[1], frame.shape[0])
        keep = [sink.add(frame) for sink in sinks]
        if not all(keep) or len(out.captions) == n_frames:
            return out
        actions, _ = model.predict(obs, deterministic=deterministic)
        obs, rewards, _, infos = env.step(actions)
        total += weight * float(np.sum(rewards[:per_copy]))
        step += 1
        record = infos[0].get("episode")  # copy 0 reports at its first index
        if record is not None:
            out.returns.append(float(record["r"]))
            out.summed.append(total)
            if n_frames is None:
                return out
            episode, step, total = episode + 1, 0, 0.0


def video_path(
    run_dir: Path, config: dict[str, Any], model_name: str, protocol: str, seed: int, folder: str | None
) -> Path:
    """``<folder or run/videos>/<algo>_<run>_<model>[_<protocol>]_seed<seed>.mp4``: distinct per run,
    model and protocol, so ``--all-seeds`` into one ``--video-folder`` overwrites nothing."""
    model = "final" if model_name == model_file(config["env"]) else Path(model_name).stem
    parts = [str(config["algo"]), run_dir.name, model] + ([protocol] if protocol != "starts" else [])
    name = re.sub(r"[^\w.-]+", "-", "_".join(parts))
    return (Path(folder) if folder else run_dir / VIDEO_FOLDER) / f"{name}_seed{seed}.mp4"


def add_recording_arguments(p: Any) -> None:
    """Add ``--gif``, ``--video``, ``--video-folder``, ``--video-length``, ``--render`` / ``--no-render``
    and ``--fps`` to the argparse parser ``p`` (``evaluate``'s)."""
    p.add_argument(
        "--gif", default=None, metavar="PATH", help="also write an animation of one episode (captioned)"
    )
    p.add_argument(
        "--video",
        action="store_true",
        help="also write an MP4 (H.264, imageio-ffmpeg) of one episode to --video-folder; each frame "
        "carries the episode, the env step and the team reward so far",
    )
    p.add_argument(
        "--video-folder",
        default=None,
        metavar="DIR",
        help=f"folder of --video (default: <run>/{VIDEO_FOLDER}/; giving it implies --video)",
    )
    p.add_argument(
        "--video-length",
        type=int,
        default=None,
        metavar="STEPS",
        help="frames (env steps) that --video, --gif and --render play (default: one episode; "
        "more plays on into the next episodes)",
    )
    p.add_argument(
        "--render",
        action="store_true",
        help="also show the episode live in a window, after the test episodes (the frames of --video); "
        "off by default, unlike rl-zoo's enjoy, as evaluate plays many episodes, often headless; needs "
        "a display",
    )
    p.add_argument(
        "--no-render",
        dest="render",
        action="store_false",
        help="rl-zoo's flag; here the default: evaluate plays its test episodes without a window",
    )
    p.add_argument("--fps", type=int, default=20, help="frames per second of --gif, --video and --render")


def _wants_video(args: Any) -> bool:
    return bool(getattr(args, "video", False) or getattr(args, "video_folder", None))


def check_recording(args: Any) -> None:
    """The options of --gif / --video / --render, checked before any episode is played.

    :raises ZooError: a bad --fps, --video-length or path, no ffmpeg for --video, no display for --render
    """
    gif, video, render = args.gif, _wants_video(args), getattr(args, "render", False)
    length = getattr(args, "video_length", None)
    if (gif or video or render) and getattr(args, "fps", 20) < 1:
        raise ZooError(f"--fps must be >= 1, got {args.fps}")
    if gif and (Path(gif).is_dir() or not Path(gif).parent.is_dir()):
        raise ZooError(f"--gif {gif}: name a file in an existing folder")
    if gif and Path(gif).suffix.lower() != ".gif":
        raise ZooError(
            f"--gif {gif}: name a .gif file (another suffix would keep one frame); --video writes MP4"
        )
    if gif:
        _check_writable("--gif", gif, Path(gif))
    if length is not None and not (gif or video or render):
        raise ZooError(
            f"--video-length {length} sets how long --video, --gif or --render play: add one of them"
        )
    if length is not None and length < 1:
        raise ZooError(f"--video-length must be >= 1 (frames, one per env step), got {length}")
    folder = getattr(args, "video_folder", None)
    if folder and Path(folder).exists() and not Path(folder).is_dir():
        raise ZooError(f"--video-folder {folder} is a file: name a folder (made if missing)")
    if folder:
        try:
            Path(folder).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ZooError(
                f"--video-folder {folder}: cannot be made ({exc.strerror}); name a writable folder"
            ) from None
        _check_writable("--video-folder", folder, Path(folder) / ".write-check")
    if video:
        check_video()
    if render:
        check_display()


def _check_writable(flag: str, given: str, probe: Path) -> None:
    """Refuse ``flag given`` when the file ``probe`` cannot be opened for writing, before any
    episode is played (a file made by the check is removed again)."""
    existed = probe.exists()
    try:
        with open(probe, "ab"):
            pass
    except OSError as exc:
        raise ZooError(f"{flag} {given}: cannot be written ({exc.strerror}); name a writable place") from None
    if not existed:
        probe.unlink(missing_ok=True)


def record(
    args: Any,
    run_dir: Path,
    config: dict[str, Any],
    model_name: str,
    protocol: str,
    play_into: Callable[[list[Sink]], Playback],
) -> None:
    """Play the episode(s) of --gif / --video / --render once, into each of them (``play_into(sinks)``,
    which closes the sinks), and say in one line per sink what it got; nothing without those flags."""
    sinks: list[Sink] = []
    video = None
    if args.gif:
        sinks.append(GifSink(args.gif, args.fps))
    if _wants_video(args):
        video = video_path(
            run_dir, config, model_name, protocol, args.seed, getattr(args, "video_folder", None)
        )
        sinks.append(VideoSink(video, args.fps))
    if getattr(args, "render", False):
        sinks.append(LiveWindow(args.fps, f"{config['algo']} on {config['env']} ({run_dir.name})"))
    if not sinks:
        return
    played = play_into(sinks)
    n = len(played.captions)
    if args.gif:
        print(f"wrote {args.gif} ({n} frames)")
    if video is not None:
        print(f"wrote {video} ({n} frames, {played.size[0]}x{played.size[1]}, {args.fps} fps)")
    if getattr(args, "render", False):
        print(f"showed {n} frames in a window")
