"""A run's figure as a PNG without matplotlib: the panels of :func:`elevator_sway.plot.figure_spec`, drawn by
Pillow.

matplotlib's import and drawing cost about half a second of CPU time, more than the warm command line's
simulation of a two-minute run. This draws the same three panels (axes, ticks, tick labels, grid, axis labels,
legend, title, the second axis of a moving run) with Pillow's line and text primitives at twice the size and
halves the image (the average of each 2 x 2 pixels smooths lines and text), in about 0.07 s of CPU. The text uses
matplotlib's own DejaVu Sans file when it is there (found without importing matplotlib), else Pillow's default
font.

:func:`elevator_sway.plot.plot_result` draws the same figure through matplotlib (``elevator-sway run --plot
full``), for a Figure to keep working on.
"""
from __future__ import annotations

import importlib.util
import math
import os
from functools import cache
from pathlib import Path

import numpy as np

from .plot import DPI, FIGSIZE, FigureSpec, Line, Panel, figure_spec, margins

__all__ = ["write_png", "nice_ticks", "tick_labels"]

SCALE = 2
"""Drawn at this multiple of the PNG's size, then averaged down: smooth lines without an antialiasing renderer."""
_GRID = (231, 231, 231)     # matplotlib's grid colour #b0b0b0 at alpha 0.3 on white
_MARGIN = 0.05              # data margin on each side, as matplotlib's axes.xmargin / ymargin
_TICK_PT, _PAD_PT, _LABELPAD_PT = 3.5, 3.5, 4.0   # tick length, tick-label pad, axis-label pad [pt]
_SIZES_PT = {"tick": 10.0, "label": 10.0, "title": 9.0, "legend": 8.0}
_DASHES_PT = {"--": (3.7, 1.6), ":": (1.0, 1.65)}  # on, off [pt per pt of line width], as matplotlib's


def _px(points: float) -> float:
    """Points [1/72 inch] to pixels of the drawing (SCALE times the PNG's)."""
    return points * DPI / 72.0 * SCALE


@cache
def _font(kind: str):
    from PIL import ImageFont

    size = _px(_SIZES_PT[kind])
    spec = importlib.util.find_spec("matplotlib")  # finds the package without importing it
    if spec is not None and spec.submodule_search_locations:
        ttf = Path(list(spec.submodule_search_locations)[0]) / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if ttf.exists():
            return ImageFont.truetype(str(ttf), size)
    return ImageFont.load_default(size)


def nice_ticks(lo: float, hi: float, bins: int) -> np.ndarray:
    """Tick values inside [lo, hi]: multiples of the smallest step 1, 2, 2.5 or 5 x 10^k that gives at most
    ``bins`` intervals over the range (matplotlib's MaxNLocator rule). Returns the ticks [unit of lo, hi]."""
    span = hi - lo
    if not span > 0:
        return np.array([lo])
    raw = span / bins
    decade = 10.0 ** math.floor(math.log10(raw))
    step = next(m * decade for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * decade >= raw * (1 - 1e-12))
    first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    return np.arange(first, last + 1) * step


SCI_BELOW, SCI_FROM = -5, 6
"""Ticks whose largest magnitude is below 1e-5 or from 1e6 up are labelled as multiples of a power of ten,
written at the axis' end (matplotlib's default ``axes.formatter.limits``)."""


def tick_labels(ticks: np.ndarray) -> tuple[list[str], str]:
    """The ticks as text with as many decimals as their step needs (``2.5, 5.0, 7.5``; ``0, 20, 40``), a minus
    sign for negative values; ticks below 1e-5 or from 1e6 up in magnitude as multiples of a power of ten.
    Returns (the labels, that power of ten as text, e.g. ``1e−13``, or an empty string)."""
    biggest = float(np.max(np.abs(ticks))) if ticks.size else 0.0
    exponent = math.floor(math.log10(biggest)) if biggest > 0 else 0
    scale = ""
    if exponent < SCI_BELOW or exponent >= SCI_FROM:
        ticks = ticks / 10.0 ** exponent
        scale = f"1e{exponent}".replace("-", "\u2212")
    if ticks.size < 2:
        return [f"{v:g}".replace("-", "\u2212") for v in ticks], scale
    step = float(ticks[1] - ticks[0])
    decimals = 0
    while decimals < 12 and abs(round(step, decimals) - step) > 1e-9 * abs(step):
        decimals += 1
    out = []
    for v in ticks:
        text = f"{v:.{decimals}f}"
        if float(text) == 0.0:
            text = text.lstrip("-")
        out.append(text.replace("-", "\u2212"))
    return out, scale


def _limits(lines: list[Line], extra: tuple[float, ...] = ()) -> tuple[float, float]:
    lo = min([float(np.min(ln.y)) for ln in lines] + list(extra))
    hi = max([float(np.max(ln.y)) for ln in lines] + list(extra))
    if hi == lo:
        lo, hi = lo - 1.0, hi + 1.0
    pad = _MARGIN * (hi - lo)
    return lo - pad, hi + pad


def _dashed(points: np.ndarray, on: float, off: float) -> list[np.ndarray]:
    """The pieces of a polyline (pixel coordinates, shape (n, 2)) that a dash pattern of ``on`` and ``off``
    pixels draws."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])  # arc length [px]
    starts = np.arange(0.0, s[-1], on + off)
    ends = np.minimum(starts + on, s[-1])
    first, last = np.searchsorted(s, starts, side="right"), np.searchsorted(s, ends, side="left")
    pieces = []
    for a, b, i, j in zip(starts, ends, first, last):
        at = np.concatenate([[a], s[i:j], [b]])
        pieces.append(np.column_stack([np.interp(at, s, points[:, 0]), np.interp(at, s, points[:, 1])]))
    return pieces


class _Canvas:
    def __init__(self, width: int, height: int):
        from PIL import Image, ImageDraw

        self.image = Image.new("RGB", (width, height), "white")
        self.draw = ImageDraw.Draw(self.image)

    def polyline(self, xy: np.ndarray, color, width: float, style: str = "-") -> None:
        w = max(1, round(width))
        if style in _DASHES_PT:
            on, off = (max(1.0, f * width) for f in _DASHES_PT[style])
            for piece in _dashed(xy, on, off):
                self.draw.line(piece.ravel().tolist(), fill=color, width=w)
        else:
            self.draw.line(xy.ravel().tolist(), fill=color, width=w, joint="curve" if w > 2 else None)

    def text(self, xy, text: str, kind: str, anchor: str, color="#000000") -> None:
        self.draw.text(xy, text, font=_font(kind), fill=color, anchor=anchor)

    def text_width(self, text: str, kind: str) -> float:
        return self.draw.textlength(text, font=_font(kind))

    def vertical_text(self, center: tuple[float, float], text: str, kind: str, color="#000000") -> None:
        """Text read from bottom to top, centred on ``center``."""
        from PIL import Image, ImageDraw

        font = _font(kind)
        left, top, right, bottom = font.getbbox(text)
        mask = Image.new("L", (right - left + 2, bottom - top + 2), 0)
        ImageDraw.Draw(mask).text((1 - left, 1 - top), text, font=font, fill=255)
        mask = mask.transpose(Image.Transpose.ROTATE_90)
        x, y = round(center[0] - mask.width / 2), round(center[1] - mask.height / 2)
        self.image.paste(color, (x, y, x + mask.width, y + mask.height), mask)


def write_png(result, path: str | os.PathLike, note: str | None = None, spec: FigureSpec | None = None) -> Path:
    """Write a run's figure (:func:`elevator_sway.plot.figure_spec`, ``note`` as the title's second line) as a
    990 x 880 pixel PNG to ``path``. Returns ``path`` as a Path."""
    spec = spec or figure_spec(result, note)
    width, height = (round(s * DPI) * SCALE for s in FIGSIZE)
    canvas = _Canvas(width, height)
    m = margins(spec)
    x0, x1 = m["left"] * width, m["right"] * width
    axes_h = (m["top"] - m["bottom"]) / (len(spec.panels) + (len(spec.panels) - 1) * m["hspace"]) * height
    t_lo, t_hi = _limits([Line(ln.t, ln.t, "", 0) for p in spec.panels for ln in p.lines])
    x_ticks = nice_ticks(t_lo, t_hi, 9)

    def to_x(t):
        return x0 + (np.asarray(t) - t_lo) / (t_hi - t_lo) * (x1 - x0)

    tick, pad, labelpad = _px(_TICK_PT), _px(_PAD_PT), _px(_LABELPAD_PT)
    spine = _px(0.8)
    for k, panel in enumerate(spec.panels):
        y0 = (1 - m["top"]) * height + k * axes_h * (1 + m["hspace"])  # top edge [px]
        y1 = y0 + axes_h
        bottom = k == len(spec.panels) - 1
        _draw_axes(canvas, panel, spec, (x0, y0, x1, y1), to_x, x_ticks, tick, pad, labelpad, spine, bottom)
        if k == 0 and spec.twin is not None:
            _draw_axes(canvas, spec.twin, spec, (x0, y0, x1, y1), to_x, x_ticks, tick, pad, labelpad, spine,
                       False, right=True)
    x_labels_y = y1 + tick + pad  # below the last panel
    canvas.text(((x0 + x1) / 2, x_labels_y + _px(_SIZES_PT["tick"]) * 1.2 + labelpad), spec.xlabel, "label", "mt")
    for i, line in enumerate(spec.title.split("\n")):
        canvas.text((width / 2, 0.02 * height + i * _px(_SIZES_PT["title"]) * 1.25), line, "title", "mt")
    image = canvas.image.reduce(SCALE)
    path = Path(path)
    image.save(path, format="PNG", compress_level=1)  # fast zlib: the PNG is larger, not worse
    return path


def _draw_axes(canvas: _Canvas, panel: Panel, spec: FigureSpec, box, to_x, x_ticks, tick, pad, labelpad, spine,
               bottom: bool, right: bool = False) -> None:
    """One panel: grid, lines, reference lines, spines, ticks and their labels, y label, legend; on the right
    (a second y axis: its own ticks and label, no grid, no frame of its own) if ``right``."""
    x0, y0, x1, y1 = box
    y_lo, y_hi = _limits(panel.lines, tuple(v for v, *_ in panel.hlines))
    y_ticks = nice_ticks(y_lo, y_hi, spec.y_bins)

    def to_y(y):
        return y1 - (np.asarray(y) - y_lo) / (y_hi - y_lo) * (y1 - y0)

    if not right:
        for xt in to_x(x_ticks):
            canvas.draw.line([xt, y0, xt, y1], fill=_GRID, width=max(1, round(_px(0.8))))
        for yt in to_y(y_ticks):
            canvas.draw.line([x0, yt, x1, yt], fill=_GRID, width=max(1, round(_px(0.8))))
    for value, color, width, style in panel.hlines:
        canvas.polyline(np.array([[x0, to_y(value)], [x1, to_y(value)]]), color, _px(width), style)
    for ln in panel.lines:
        xy = np.column_stack([np.clip(to_x(ln.t), x0, x1), np.clip(to_y(ln.y), y0, y1)])
        canvas.polyline(xy, ln.color, _px(ln.width), ln.style)
    if not right:
        canvas.draw.rectangle([x0, y0, x1, y1], outline="#000000", width=max(1, round(spine)))
        for xt in to_x(x_ticks):
            canvas.draw.line([xt, y1, xt, y1 + tick], fill="#000000", width=max(1, round(spine)))
        if bottom:
            labels, scale = tick_labels(x_ticks)
            for xt, text in zip(to_x(x_ticks), labels):
                canvas.text((xt, y1 + tick + pad), text, "tick", "mt")
            if scale:
                canvas.text((x1, y1 + tick + pad + 1.3 * _px(_SIZES_PT["tick"])), scale, "tick", "rt")
    side = x1 if right else x0
    sign = 1 if right else -1
    labels, scale = tick_labels(y_ticks)
    if scale:  # above the axis' end, as matplotlib's offset text
        canvas.text((side, y0 - 0.15 * _px(_SIZES_PT["legend"])), scale, "legend", "rb" if right else "lb")
    for yt, text in zip(to_y(y_ticks), labels):
        canvas.draw.line([side, yt, side + sign * tick, yt], fill="#000000", width=max(1, round(spine)))
        canvas.text((side + sign * (tick + pad), yt), text, "tick", "lm" if right else "rm")
    widest = max(canvas.text_width(text, "tick") for text in labels)
    size = _px(_SIZES_PT["label"])
    canvas.vertical_text((side + sign * (tick + pad + widest + labelpad + 0.6 * size), (y0 + y1) / 2), panel.ylabel,
                         "label", panel.label_color)
    if panel.legend:
        _legend(canvas, [ln for ln in panel.lines if ln.label], (x0, y0, x1, y1))


def _legend(canvas: _Canvas, lines: list[Line], box) -> None:
    """A framed legend in the upper right corner of ``box``: a short line of each line's colour and its label."""
    if not lines:
        return
    x0, y0, x1, y1 = box
    size = _px(_SIZES_PT["legend"])
    sample, gap, border = 2.0 * size, 0.8 * size, 0.5 * size
    row = 1.3 * size
    inner = sample + gap + max(canvas.text_width(ln.label, "legend") for ln in lines)
    w, h = inner + 2 * border, len(lines) * row + 2 * border - (row - size)
    right, top = x1 - 0.5 * size, y0 + 0.5 * size
    canvas.draw.rounded_rectangle([right - w, top, right, top + h], radius=round(0.2 * size), fill="#ffffff",
                                  outline="#d0d0d0", width=max(1, round(_px(0.8))))
    for i, ln in enumerate(lines):
        yc = top + border + i * row + size / 2
        xs = right - w + border
        canvas.polyline(np.array([[xs, yc], [xs + sample, yc]]), ln.color, max(_px(ln.width), _px(1.0)), ln.style)
        canvas.text((xs + sample + gap, yc), ln.label, "legend", "lm")
