"""Text in video frames: Pillow draws with DejaVu Sans Mono (shipped with matplotlib).

A monospaced font keeps the numbers of the overlay from jittering between frames; DejaVu
covers the Greek letters and the true minus sign (U+2212) of the labels. Without that file
Pillow's own scalable default font is used (Pillow >= 10.1).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

WHITE = (255, 255, 255)
MINUS = "\u2212"  # typographic minus: as wide as '+', unlike the hyphen


@functools.lru_cache(maxsize=8)
def font(size: int) -> ImageFont.FreeTypeFont:
    """The overlay font at ``size`` px (cached)."""
    import matplotlib

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSansMono.ttf"
    try:
        return ImageFont.truetype(str(path), size)
    except OSError:  # pragma: no cover - matplotlib without its fonts
        default = ImageFont.load_default(size=size)
        if not isinstance(default, ImageFont.FreeTypeFont):  # bitmap font: no getmetrics()
            raise RuntimeError("text overlays need Pillow with FreeType") from None
        return default


def text_size(height: int) -> int:
    """Font size (px) for frames ``height`` px high: 15 px at 480, never below 11 px."""
    return max(11, round(height / 32))


def signed(x: float, fmt: str, plus: bool = True) -> str:
    """``x`` formatted with ``fmt`` (no sign), a ``+``/``−`` sign, and ``n/a`` if not finite."""
    if not math.isfinite(x):
        return "n/a"
    body = format(abs(x), fmt)
    if x < 0 and float(body) != 0.0:
        return MINUS + body
    return ("+" if plus else "") + body


def draw_text(
    img: np.ndarray,
    lines: list[str],
    x: int = 6,
    y: int = 6,
    size: int = 15,
    colors: list[tuple[int, int, int]] | None = None,
    background: bool = True,
) -> np.ndarray:
    """Draw ``lines`` of text into ``img`` (H, W, 3 uint8) in place, top-left at ``(x, y)``.

    ``size`` is the font size in px; ``colors`` one RGB per line (default white).
    ``background`` darkens the text box for contrast. Text outside the image is clipped.
    Returns ``img``.
    """
    if not lines:
        return img
    f = font(int(size))
    ascent, descent = f.getmetrics()
    lh = ascent + descent + max(1, round(0.15 * size))
    pad = max(2, size // 4)
    H, W = img.shape[:2]
    w = max(f.getlength(s) for s in lines)
    x0, y0 = max(x - pad, 0), max(y - pad, 0)
    x1, y1 = min(int(math.ceil(x + w)) + pad, W), min(y + len(lines) * lh + pad, H)
    if x1 <= x0 or y1 <= y0:
        return img
    box = img[y0:y1, x0:x1]
    if background:
        box[:] = (box.astype(np.uint16) * 3 // 8).astype(np.uint8)
    pil = Image.fromarray(np.ascontiguousarray(box))
    draw = ImageDraw.Draw(pil)
    for i, s in enumerate(lines):
        col = tuple(colors[i]) if colors else WHITE
        draw.text((x - x0, y - y0 + i * lh), s, font=f, fill=col)
    box[:] = np.asarray(pil)
    return img
