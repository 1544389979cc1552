"""The compiled CSV writer writes what np.savetxt(fmt="%.9g") writes, byte for byte."""
from __future__ import annotations

import io

import numpy as np
import pytest

from elevator_sway import csvtext


def savetxt_bytes(data: np.ndarray) -> bytes:
    """The independent reference: numpy's own writer with Python's %.9g."""
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", fmt="%.9g")
    return buf.getvalue().encode("ascii")


def test_every_bit_pattern():
    """Random float64 bit patterns cover every exponent (subnormals included) and every mantissa."""
    bits = np.random.default_rng(14).integers(0, 2**63, size=(40_000, 5), dtype=np.uint64)
    data = np.where(bits % 2 == 0, 1, -1) * bits.view(np.float64)
    data[~np.isfinite(data)] = 1.0
    assert csvtext.format_rows(data) == savetxt_bytes(data)


def test_simulation_like_magnitudes():
    """Values of the magnitudes a run writes (1e-12 .. 1e12), integers and exact halves (rounding ties)."""
    rng = np.random.default_rng(15)
    data = rng.standard_normal((20_000, 4)) * 10.0 ** rng.integers(-12, 13, size=(20_000, 4))
    ints = rng.integers(-10**12, 10**12, size=(2_000, 4)).astype(float)
    halves = (rng.integers(1, 10**9, size=(2_000, 4)) + 0.5) * 10.0 ** rng.integers(-4, 5, size=(2_000, 4))
    for d in (data, ints, halves):
        assert csvtext.format_rows(d) == savetxt_bytes(d)


@pytest.mark.parametrize("value", [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 5e-324, -5e-324,
                                   2.2250738585072014e-308, 1.7976931348623157e308, 1e-5, 1e-4, 9.9999999995e-5,
                                   0.1, 0.3, 0.5, 1.0, 2.5, 100.0, 99999999.5, 123456789.0, 999999999.5, 1e9,
                                   1234567890.0, 1234567895.0, 1e16, 1e100, 1e-100])
def test_special_values(value):
    """Zeros, non-finite values, the extremes of float64, ties and the fixed/exponent boundaries."""
    data = np.array([[value, -value, 1.0]])
    assert csvtext.format_rows(data) == savetxt_bytes(data)


def test_a_run_written_by_save_csv_is_savetxt_text(tmp_path):
    """Result.save_csv writes the header and then exactly savetxt's text of the data."""
    import elevator_sway as es

    res = es.simulate("stationary-bottom", duration=0.5, progress=False)
    path = res.save_csv(tmp_path / "run.csv")
    assert path.read_bytes() == (",".join(res.columns) + "\n").encode() + savetxt_bytes(res.data)


def test_shapes():
    """An empty array writes nothing; a single row ends in a newline; a 1-D array is refused, naming data."""
    assert csvtext.format_rows(np.empty((0, 3))) == b""
    assert csvtext.format_rows(np.array([[1.0, 2.0]])) == b"1,2\n"
    with pytest.raises(ValueError, match="data"):
        csvtext.format_rows(np.array([1.0, 2.0]))
