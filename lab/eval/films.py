"""What people look at after an evaluation: a contact sheet of the failed episodes (the first and the
last frame of each one's film, side by side, labelled), beside the report's tables."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sim.recording import captioned, read_video

CELL = 160  # pixels per frame on the sheet
PER_ROW = 2  # episodes per row (each is two frames: first, last)
MAX_EPISODES = 60  # a sheet larger than this is no longer read at a glance


def first_and_last(video: str | Path) -> tuple[np.ndarray, np.ndarray]:
    frames = read_video(video)
    return np.asarray(frames[0]), np.asarray(frames[-1])


def _cell(frame: np.ndarray, label: str) -> np.ndarray:
    from PIL import Image

    img = Image.fromarray(np.asarray(frame, dtype=np.uint8)).resize((CELL, CELL))
    return captioned(np.asarray(img), [label])


def contact_sheet(episodes: Sequence[tuple[str, str | Path]], out: Path) -> Path | None:
    """``episodes``: (label, film) of each failed episode. Writes ``out`` (PNG): per episode its first frame
    and its last, labelled; None when no episode has a film. At most MAX_EPISODES, in the order given."""
    from PIL import Image

    cells = []
    for label, video in list(episodes)[:MAX_EPISODES]:
        if not Path(video).is_file():
            continue
        first, last = first_and_last(video)
        cells.append(np.concatenate([_cell(first, f"{label} start"), _cell(last, "end")], axis=1))
    if not cells:
        return None
    blank = np.full_like(cells[0], 255)
    cells += [blank] * (-len(cells) % PER_ROW)
    rows = [np.concatenate(cells[i:i + PER_ROW], axis=1) for i in range(0, len(cells), PER_ROW)]
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)
    return out
