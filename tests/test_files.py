"""Untrusted input files (issue 7): a recorded roof sway CSV is parsed as plain text and refused with line and field."""
import numpy as np
import pytest

from elevator_sway import cli
from elevator_sway.experiments import tabulated_sway_from_csv


@pytest.mark.parametrize("text,where", [
    ("t,y\n0,0\n", ":1: needs columns 'time' and 'y_roof'"),
    ("time,y_roof\n0,0\n1,\n", ":3: field 'y_roof' is missing"),
    ("time,y_roof\n0,0\n1,abc\n", ":3: field 'y_roof' = 'abc' is not a number"),
    ("time,y_roof\n0,0\n1,nan\n", ":3: field 'y_roof' = 'nan' is not finite"),
    ("time,y_roof\n0,0\n0,0.1\n", ":3: field 'time' = '0' does not increase"),
    ("time,y_roof,v_roof\n0,0,0\n1,0.1,__import__('os')\n", ":3: field 'v_roof'"),
    ("time,y_roof\n0,0\n", "at least two rows"),
])
def test_malformed_sway_csv_is_refused_with_line_and_field(tmp_path, text, where):
    """Each malformed file is refused with a ValueError naming the line and the field; nothing is evaluated."""
    path = tmp_path / "sway.csv"
    path.write_text(text)
    with pytest.raises(ValueError) as err:
        tabulated_sway_from_csv(str(path))
    assert where in str(err.value)


def test_recorded_sway_drives_a_cli_run(tmp_path, capsys):
    """`run --sway-csv` replaces the paper's sine by the record; the roof column follows it."""
    path = tmp_path / "record.csv"
    t = np.arange(0, 4.001, 0.01)
    path.write_text("time,y_roof\n" + "\n".join(f"{a:.3f},{0.02 * np.sin(a):.6f}" for a in t) + "\n")
    assert cli.main(["run", "stationary-middle", "--sway-csv", str(path), "--duration", "4", "--out",
                     str(tmp_path / "o"), "--quiet"]) == 0
    assert "roof sway from record.csv" in capsys.readouterr().out
    data = np.genfromtxt(tmp_path / "o" / "stationary-middle--sway=record.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["buildingy_roof"], 0.02 * np.sin(data["time"]), atol=2e-6)
    assert cli.main(["run", "stationary-middle", "--sway-csv", str(tmp_path / "missing.csv"), "--out",
                     str(tmp_path / "o")]) == 4  # unreadable file: the write/IO error path


def test_a_record_shorter_than_the_run_is_said(tmp_path, capsys):
    path = tmp_path / "short.csv"
    t = np.arange(0, 2.001, 0.01)
    path.write_text("time,y_roof\n" + "\n".join(f"{a:.3f},{0.02 * np.sin(a):.6f}" for a in t) + "\n")
    args = ["run", "stationary-middle", "--sway-csv", str(path), "--out", str(tmp_path / "o"), "--quiet"]
    assert cli.main(args + ["--duration", "2"]) == 0
    assert "warning" not in capsys.readouterr().err
    assert cli.main(args + ["--duration", "3"]) == 0
    assert "covers [0, 2] s and the run [0, 3] s" in capsys.readouterr().err
