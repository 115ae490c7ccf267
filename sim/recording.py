"""Episode recording: per-step robot states (and actions), and rendered frames written to MP4 or GIF.

A recorder only stores what it is given, so recording never forces rendering: frames exist only
for the steps where the caller rendered (``EpisodeRecorder.capture`` renders on demand).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidInput, InvalidState
from sim.types import Observation

VIDEO_SUFFIXES = (".mp4", ".gif")


@dataclass
class EpisodeRecorder:
    """Collects one episode. ``record(obs, action)`` after each step; ``save(dir)`` writes it out."""

    camera: str = "agentview"
    fps: int = 20
    states: list[np.ndarray] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)
    frame_steps: list[int] = field(default_factory=list)

    def record(self, obs: Observation, action: np.ndarray | None = None) -> None:
        """Store the robot state of ``obs`` (and its image from ``camera`` if it was rendered)."""
        self.steps.append(int(obs.step))
        self.states.append(np.asarray(obs.robot_state, dtype=float).copy())
        self.actions.append(np.full(7, np.nan) if action is None else np.asarray(action, dtype=float).copy())
        if self.camera in obs.images:
            self.add_frame(obs.images[self.camera], obs.step)

    def capture(self, session: Any, size: int = 128) -> Observation:
        """Render the session now, record the observation with its frame, and return it."""
        obs = session.observe(cameras=(self.camera,), size=size)
        self.add_frame(obs.images[self.camera], obs.step)
        return obs

    def add_frame(self, image: np.ndarray, step: int) -> None:
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise InvalidInput(f"a frame must be HxWx3 uint8, got {img.shape} {img.dtype}", field="image")
        if self.frames and img.shape != self.frames[0].shape:
            raise InvalidInput(f"frame size {img.shape} differs from the episode's {self.frames[0].shape}",
                               field="image")
        self.frames.append(img.copy())
        self.frame_steps.append(int(step))

    def state_array(self) -> np.ndarray:
        """(n_steps, 16) robot states in recording order."""
        return np.stack(self.states) if self.states else np.zeros((0, 16))

    def save_video(self, path: str | Path) -> Path:
        """Frames to ``path`` (.mp4 via imageio-ffmpeg, .gif via Pillow)."""
        import imageio.v2 as imageio

        p = Path(path)
        if p.suffix.lower() not in VIDEO_SUFFIXES:
            raise InvalidInput(f"video path must end in {' or '.join(VIDEO_SUFFIXES)}, got {p.name!r}", field="path")
        if not self.frames:
            raise InvalidState("no frames were recorded (render with observe(cameras=...) or capture())")
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.suffix.lower() == ".mp4":
            # 16-pixel multiples keep libx264 from resizing; macro_block_size=1 keeps 128x128 as is.
            imageio.mimwrite(p, list[Any](self.frames), fps=self.fps, codec="libx264", macro_block_size=1,
                             pixelformat="yuv420p")
        else:
            imageio.mimwrite(p, list[Any](self.frames), duration=1000.0 / self.fps, loop=0)
        return p

    def save(self, directory: str | Path, video: str | None = "mp4") -> dict[str, str]:
        """Write ``states.npz`` (steps, states, actions, frame_steps), ``episode.json`` and, when
        frames exist, ``episode.<video>``. Returns the written paths by kind."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        out: dict[str, str] = {}
        npz = d / "states.npz"
        np.savez_compressed(npz, steps=np.asarray(self.steps, dtype=np.int64), states=self.state_array(),
                            actions=np.stack(self.actions) if self.actions else np.zeros((0, 7)),
                            frame_steps=np.asarray(self.frame_steps, dtype=np.int64))
        out["states"] = str(npz)
        if video and self.frames:
            out["video"] = str(self.save_video(d / f"episode.{video}"))
        meta = {"n_steps": len(self.steps), "n_frames": len(self.frames), "camera": self.camera, "fps": self.fps,
                "files": {k: Path(v).name for k, v in out.items()}}
        (d / "episode.json").write_text(json.dumps(meta, indent=2))
        out["meta"] = str(d / "episode.json")
        return out


def captioned(image: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """The frame with ``lines`` written on a dark band along its bottom (what is running, by whom), so
    a film says which subtask and policy each moment belongs to. Lines too long for the frame are cut."""
    from PIL import Image, ImageDraw, ImageFont

    lines = [ln for ln in lines if ln]
    if not lines:
        return image
    img = Image.fromarray(np.asarray(image, dtype=np.uint8))
    w, h = img.size
    font = ImageFont.load_default(size=max(8, h // 22))
    if not isinstance(font, ImageFont.FreeTypeFont):  # given a size, PIL loads its FreeType font or raises
        raise RuntimeError(f"PIL returned a {type(font).__name__} for a sized default font, not a FreeTypeFont")
    line_h = int(font.size * 1.25)
    band = line_h * len(lines) + 4
    draw = ImageDraw.Draw(img, "RGBA")
    draw.rectangle([0, h - band, w, h], fill=(0, 0, 0, 160))
    for k, text in enumerate(lines):
        while text and draw.textlength(text, font=font) > w - 6:
            text = text[:-2] + "…" if len(text) > 2 else ""
        draw.text((3, h - band + 2 + k * line_h), text, fill=(255, 255, 255, 255), font=font)
    return np.asarray(img)


def load_states(path: str | Path) -> dict[str, np.ndarray]:
    """Read back a ``states.npz`` written by ``EpisodeRecorder.save``."""
    with np.load(Path(path)) as f:
        return {k: f[k] for k in f.files}


def read_video(path: str | Path) -> Sequence[np.ndarray]:
    """Decode a recorded video into frames (for tests and inspection)."""
    import imageio.v2 as imageio

    return [np.asarray(f) for f in imageio.mimread(Path(path), memtest=False)]
