"""Every script in examples/ runs: exit 0, and it leaves its figure (``<script name>.png``) in the folder it is given."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_there_are_examples():
    assert [s.name for s in SCRIPTS if s.name == "custom_scenario.py"] == ["custom_scenario.py"]


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_example_runs(script, tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(script), str(out)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 0, f"{script.name} failed:\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    png = out / f"{script.stem}.png"
    assert png.exists(), f"{script.name} did not write {png.name}; wrote {sorted(os.listdir(out)) if out.exists() else []}"
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    assert png.stat().st_size > 10_000
    assert r.stdout.strip(), "an example should say what it found"
