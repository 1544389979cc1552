"""docs/control.md's worked controller design runs and prints what the page shows (the README links it)."""
import contextlib
import io
import re
from pathlib import Path

PAGE = Path(__file__).resolve().parent.parent / "docs" / "control.md"


def test_controller_design_example_runs_and_matches_its_printed_output():
    text = PAGE.read_text()
    section = text[text.index("## Worked example: active guides"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    shown = re.search(r"```text\n(.*?)```", section, re.S).group(1).strip()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "docs/control.md", "exec"), {})
    printed = out.getvalue().strip()
    got, want = printed.splitlines(), shown.splitlines()
    assert got[0] == want[0] and got[1] == want[1]  # the state count and error, the stability
    # the peaks to the printed digits (the run is deterministic)
    assert re.findall(r"[\d.]+", got[2]) == re.findall(r"[\d.]+", want[2]), (got[2], want[2])
