"""Figures written as compact PNG files: a palette of at most :data:`COLOURS` colours, no
dithering, zlib at its best (line plots lose nothing visible; a third of the RGBA file's size).
Every figure the package and its scripts write goes through :func:`save_png`, so regenerated
docs keep their size budget (tests/test_layout.py)."""

from __future__ import annotations

import io
from pathlib import Path

COLOURS = 64


def save_png(fig, path: str | Path, dpi: float) -> None:
    """Save the matplotlib figure ``fig`` at ``dpi`` as a palette PNG at ``path``."""
    from PIL import Image  # matplotlib's own dependency

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    compact_png(Image.open(buf)).save(path, format="PNG", optimize=True)


def compact_png(image):
    """``image`` (a PIL image) as a palette image of at most :data:`COLOURS` colours."""
    from PIL import Image

    return image.convert("RGB").quantize(
        colors=COLOURS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
    )


__all__ = ["COLOURS", "compact_png", "save_png"]
