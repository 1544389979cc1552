"""quickplot.py: the run's figure drawn by Pillow, without matplotlib, as the command line writes it."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import elevator_sway as es
from elevator_sway import quickplot
from elevator_sway.plot import C0, C1, C2, C3, figure_spec, margins
from helpers import run_main


@pytest.fixture(scope="module")
def moving():
    """up-5's first 12 s: the car moves, so the figure has a second y axis (the rope length)."""
    return es.simulate("up-5", duration=12.0, progress=False)


@pytest.fixture(scope="module")
def parked():
    """stationary-bottom's first 30 s: the retainer plate takes load, so the legend has two entries."""
    return es.simulate("stationary-bottom", duration=30.0, progress=False)


def _rgb(hex_color: str) -> np.ndarray:
    return np.array([int(hex_color[k:k + 2], 16) for k in (1, 3, 5)])


def _near(pixels: np.ndarray, hex_color: str, tol: int = 40) -> np.ndarray:
    """Mask of the pixels within ``tol`` of a colour in every channel."""
    return np.all(np.abs(pixels.astype(int) - _rgb(hex_color)) <= tol, axis=-1)


@pytest.mark.parametrize(("lo", "hi", "bins"), [(-6.0, 126.0, 9), (-2.3, 48.3, 9), (-0.856, 0.856, 5),
                                                (-57.0, 1195.0, 5), (-0.52, 10.9, 5), (-611.0, 12800.0, 5),
                                                (0.00123, 0.00456, 5), (-3.0e-5, 2.0e-5, 5), (16.0, 175.0, 9)])
def test_ticks_are_matplotlibs_maxnlocator_ticks(lo, hi, bins):
    """The tick rule equals matplotlib's MaxNLocator (steps 1, 2, 2.5, 5, 10) inside the axis limits."""
    from matplotlib.ticker import MaxNLocator

    theirs = MaxNLocator(nbins=bins, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    theirs = theirs[(theirs >= lo - 1e-12 * (hi - lo)) & (theirs <= hi + 1e-12 * (hi - lo))]
    np.testing.assert_allclose(quickplot.nice_ticks(lo, hi, bins), theirs, rtol=0, atol=1e-12 * (hi - lo))


def test_tick_labels_carry_the_decimals_their_step_needs():
    def labels(ticks):
        text, scale = quickplot.tick_labels(np.array(ticks))
        assert scale == ""
        return text

    assert labels([0.0, 2.5, 5.0, 7.5, 10.0]) == ["0.0", "2.5", "5.0", "7.5", "10.0"]
    assert labels([0.0, 20.0, 40.0]) == ["0", "20", "40"]
    assert labels([-0.5, 0.0, 0.5]) == ["\u22120.5", "0.0", "0.5"]
    assert labels([-0.25, -0.0, 0.25]) == ["\u22120.25", "0.00", "0.25"]
    assert labels([0.0, 5000.0, 10000.0]) == ["0", "5000", "10000"]


def test_tiny_and_huge_ticks_are_multiples_of_a_power_of_ten():
    """Below 1e-5 and from 1e6 up (matplotlib's default limits) the labels stay short and the power is given."""
    assert quickplot.tick_labels(np.array([-2e-13, -1e-13, 0.0, 1e-13, 2e-13])) == (
        ["\u22122", "\u22121", "0", "1", "2"], "1e\u221213")
    assert quickplot.tick_labels(np.array([0.0, 2.5e6, 5e6, 7.5e6, 1e7])) == (
        ["0.00", "0.25", "0.50", "0.75", "1.00"], "1e7")
    assert quickplot.tick_labels(np.array([-5e-6, 0.0, 5e-6])) == (["\u22125", "0", "5"], "1e\u22126")
    assert quickplot.tick_labels(np.array([-2e-5, 0.0, 2e-5]))[1] == ""


def test_a_run_without_sway_keeps_its_labels_inside_the_figure(tmp_path):
    """No sway: the rope midpoint is round-off (about 1e-13 m); its tick labels stay short, so the y label is
    drawn and nothing is cut at the left edge."""
    res = es.simulate("stationary-bottom", es.Parameters(A_roof=0.0), duration=1.0, progress=False)
    assert 0 < np.max(np.abs(res["rope.y_mid"])) < 1e-9
    img = np.asarray(Image.open(quickplot.write_png(res, tmp_path / "z.png")).convert("RGB"))
    m = margins(figure_spec(res))
    axes_h = (m["top"] - m["bottom"]) / (3 + 2 * m["hspace"]) * 880
    band = slice(round((1 - m["top"]) * 880), round((1 - m["top"]) * 880 + axes_h))
    dark = img[band].sum(axis=-1) < 384
    assert dark[:, :4].sum() == 0, "something is cut at the left edge"
    assert dark[:, 4:round(m["left"] * 990) - 30].sum() > 100, "no y label left of the tick labels"


def test_dashes_cover_about_their_share_of_the_line():
    """A 3:1 dash pattern along a 400-pixel line draws three quarters of it, in 50 pieces."""
    pieces = quickplot._dashed(np.array([[0.0, 10.0], [400.0, 10.0]]), 6.0, 2.0)
    drawn = sum(p[-1, 0] - p[0, 0] for p in pieces)
    assert len(pieces) == 50
    assert drawn == pytest.approx(0.75 * 400)


def test_the_png_has_the_panels_lines_where_the_spec_puts_them(parked, tmp_path):
    """990 x 880 pixels; each panel's line colour appears inside that panel's box and hardly elsewhere; text
    (dark pixels) left of the axes (y labels, tick labels) and below them (time axis)."""
    path = quickplot.write_png(parked, tmp_path / "p.png")
    img = np.asarray(Image.open(path).convert("RGB"))
    assert img.shape == (880, 990, 3)
    spec = figure_spec(parked)
    m = margins(spec)
    axes_h = (m["top"] - m["bottom"]) / (3 + 2 * m["hspace"]) * 880
    tops = [(1 - m["top"]) * 880 + k * axes_h * (1 + m["hspace"]) for k in range(3)]
    x0, x1 = round(m["left"] * 990), round(m["right"] * 990)
    for k, color in enumerate((C0, C1, C2)):
        band = slice(round(tops[k]), round(tops[k] + axes_h))
        inside = _near(img[band, x0:x1], color).sum()
        assert inside > 500, (k, color, inside)
        assert _near(img, color).sum() < 1.2 * inside + 200  # (the legend's sample line)
    assert _near(img[round(tops[1]):round(tops[1] + axes_h), x0:x1], C3).sum() > 100  # the plate force
    dark = img.sum(axis=-1) < 384  # darker than mid grey
    assert dark[:, :x0 - 10].sum() > 1000, "no y labels or tick labels"
    assert dark[round(tops[2] + axes_h) + 10:, x0:x1].sum() > 500, "no time-axis labels"
    assert dark[:round(tops[0]) - 5].sum() > 300, "no title"


def test_a_moving_run_gets_its_rope_length_axis_on_the_right(moving, tmp_path):
    """up-5: tick labels and the rope-length label right of the first panel; none there for a parked run."""
    img = np.asarray(Image.open(quickplot.write_png(moving, tmp_path / "m.png")).convert("RGB"))
    x1 = round(margins(figure_spec(moving))["right"] * 990)
    assert (img[:300, x1 + 10:].sum(axis=-1) < 450).sum() > 300


def test_the_command_line_draws_without_matplotlib_and_full_draws_with_it(tmp_path):
    """``run`` (default --plot fast) never imports matplotlib; --plot full does; --no-plot writes the CSV only."""
    code = ("import sys; from elevator_sway.cli import main; rc = main(sys.argv[1:]); "
            "print('MPL' if 'matplotlib' in sys.modules else 'NOMPL'); sys.exit(rc)")
    base = ["run", "stationary-bottom", "--duration", "0.5", "--quiet", "--out"]
    fast = subprocess.run([sys.executable, "-c", code, *base, str(tmp_path / "fast")], capture_output=True, text=True)
    assert fast.returncode == 0, fast.stderr
    assert fast.stdout.strip().endswith("NOMPL")
    full = subprocess.run([sys.executable, "-c", code, *base, str(tmp_path / "full"), "--plot", "full"],
                          capture_output=True, text=True)
    assert full.returncode == 0, full.stderr
    assert full.stdout.strip().endswith("MPL") and not full.stdout.strip().endswith("NOMPL")
    for folder in ("fast", "full"):
        with Image.open(tmp_path / folder / "stationary-bottom.png") as im:
            assert im.size == (990, 880)
    rc, out, err = run_main(base + [str(tmp_path / "none"), "--no-plot"])
    assert rc == 0, err
    assert sorted(p.name for p in (tmp_path / "none").iterdir()) == ["stationary-bottom.csv"]
    assert out.strip().splitlines()[-1].strip() == f"wrote {tmp_path / 'none' / 'stationary-bottom.csv'}"


def test_both_renderers_put_the_same_ticks_on_the_rope_length_axis():
    """matplotlib's second y axis (the rope length) has at most ``y_bins`` intervals, as the Pillow renderer's:
    its ticks inside its limits are :func:`quickplot.nice_ticks` of those limits (the whole up-5 run, whose
    150 m of travel matplotlib's default locator would tick every 25 m)."""
    whole = es.simulate("up-5", progress=False)
    spec = figure_spec(whole)
    fig = es.plot.plot_result(whole, None)
    try:
        twin = fig.axes[-1]
        assert twin.get_ylabel() == spec.twin.ylabel
        lo, hi = twin.get_ylim()
        theirs = [v for v in twin.get_yticks() if lo <= v <= hi]
        np.testing.assert_allclose(theirs, quickplot.nice_ticks(lo, hi, spec.y_bins), atol=1e-9 * (hi - lo))
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_a_long_title_is_wrapped_inside_the_figure(parked, tmp_path):
    """The operated quake run's description is about 300 characters: the title is wrapped into lines of at most
    TITLE_CHARS with every word kept, the panels move down for it, and no title text touches the PNG's edges."""
    from elevator_sway.plot import TITLE_CHARS

    words = " ".join(["sway-control operation (trip at 0.1 m roof sway for 2 s, safe landings 6-36);"] * 4)
    spec = figure_spec(parked, note=words)
    lines = spec.title.split("\n")
    assert len(lines) >= 4 and all(len(line) <= TITLE_CHARS for line in lines)
    assert " ".join(lines) == f"{parked.scenario.name} - {parked.scenario.description} {words}"
    m = margins(spec)
    assert m["top"] == pytest.approx(0.95 - 0.02 * (len(lines) - 1))
    img = np.asarray(Image.open(quickplot.write_png(parked, tmp_path / "t.png", note=words)).convert("RGB"))
    band = img[:round((1 - m["top"]) * 880) - 8]  # above the first panel's top tick label
    dark = band.sum(axis=-1) < 384
    assert dark.sum() > 1000, "no title"
    assert dark[:, :6].sum() == 0 and dark[:, -6:].sum() == 0, "the title is cut at an edge"
