"""Wall time of the four co-simulation masters on the same files, side by side: ``python benchmarks/bench_masters.py``.

Runs stationary-bottom (120 s) and up-5 (46 s) at a 10 ms step in each master, alternately, ``--repeat`` times
(best kept), from the FMUs and SSPs of ``build/`` (``python build_fmu.py`` first):

- fmpy: :func:`elevator_sway.fmu.master.cosimulate` in this process (the master adds next to nothing per step,
  so its time is the FMUs' own cost);
- Ecos (``ecos simulate``, its process timed, loading included): with the runner's CSV of the 31 compared
  columns (:func:`elevator_sway.fmu.ecos.run_ecos`), with no CSV (``--noCsv``), and with Ecos's default CSV of
  every variable (104 variables: the Real parameters, Integers and Booleans too);
- libcosim (:func:`elevator_sway.fmu.libcosim.run_libcosim`, the simulation timed inside its process): with the
  31 columns in a time-series observer, and with no observer;
- the C API host (``tests/minimal_host.py --ssp``, its process timed: Python ctypes calls per variable).

Prints a table of wall times [s] and real-time factors; each master's own cost per step [us], (wall - its
loading - the fmpy master's wall) / steps (the Ecos and C API processes' loading is timed by a run of 0.1 s and of
one step); and the peak |rope.y_mid| [m] each produced.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from elevator_sway.experiments import experiment  # noqa: E402
from elevator_sway.fmu.ecos import ecos_executable, run_ecos  # noqa: E402
from elevator_sway.fmu.libcosim import run_libcosim  # noqa: E402
from elevator_sway.fmu.master import cosimulate  # noqa: E402

EXPERIMENTS = ("stationary-bottom", "up-5")


def _ecos_raw(ssp: Path, stop: float, extra: list[str], work: Path) -> float:
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    r = subprocess.run([str(ecos_executable()), "simulate", "--path", str(ssp), "--stepSize", "0.01", "--stopTime",
                        repr(stop + 0.005), *extra], cwd=work, capture_output=True, text=True,
                       env={**os.environ, "TMPDIR": str(work)})
    wall = time.perf_counter() - t0
    if r.returncode != 0 or "rror" in r.stdout + r.stderr:  # (Ecos exits 0 after an FMU error)
        raise RuntimeError(r.stdout[-2000:] + r.stderr[-2000:])
    return wall


def _capi(ssp: Path, stop: float, work: Path) -> tuple[float, float]:
    out = work / "capi.csv"
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, str(ROOT / "tests" / "minimal_host.py"), "--ssp", str(ssp), repr(stop),
                        str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(r.stdout[-2000:] + r.stderr[-2000:])
    header = out.read_text().split("\n", 1)[0].split(",")
    y = np.loadtxt(out, delimiter=",", skiprows=1, usecols=[header.index("rope.y_mid")])
    return wall, float(np.abs(y).max())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=2, help="runs of each (best kept; default 2)")
    parser.add_argument("--build", default=str(ROOT / "build"), help="folder of fmu/ and ssp/ (default build/)")
    args = parser.parse_args(argv)
    build = Path(args.build)
    rows: dict[tuple[str, str], list[float]] = {}
    peaks: dict[tuple[str, str], float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in EXPERIMENTS:  # warm-up: every FMU compiled and cached once, in a C++ host and in this process
            run_ecos(build / "ssp" / f"{name}.ssp", name, 1.0, 0.01, work / "warm")
            cosimulate(name, duration=1.0, fmu_dir=build / "fmu", progress=False)
        for _rep in range(args.repeat):
            for name in EXPERIMENTS:
                ssp = (build / "ssp" / f"{name}.ssp").resolve()
                stop = experiment(name).duration

                def keep(master, wall, peak=None, name=name):
                    rows.setdefault((master, name), []).append(wall)
                    if peak is not None:
                        peaks[(master, name)] = peak

                t0 = time.perf_counter()
                res = cosimulate(name, fmu_dir=build / "fmu", progress=False)
                keep("fmpy (in process)", time.perf_counter() - t0, float(np.abs(res["rope.y_mid"]).max()))
                t0 = time.perf_counter()
                out = run_ecos(ssp, name, stop, 0.01, work / "ecos")
                keep("Ecos, runner (31-column CSV)", time.perf_counter() - t0,
                     float(np.abs(out["elevator::rope.y_mid"]).max()))
                keep("Ecos --noCsv", _ecos_raw(ssp, stop, ["--noCsv", "--parameterSet", name], work / "raw"))
                keep("Ecos, its default CSV (every variable)", _ecos_raw(ssp, stop, ["--parameterSet", name],
                                                                         work / "raw"))
                out = run_libcosim(ssp, name, stop, workdir=work / "lc")
                keep("libcosim, runner (31 columns), simulation only", float(out["wall_time"]),
                     float(np.abs(out["elevator::rope.y_mid"]).max()))
                out = run_libcosim(ssp, name, stop, columns=[], workdir=work / "lc")
                keep("libcosim, no observer, simulation only", float(out["wall_time"]))
                wall, peak = _capi(ssp, stop, work)
                keep("C API host (ctypes, process)", wall, peak)
                keep("Ecos loading only (--noCsv, 0.1 s)", _ecos_raw(ssp, 0.1, ["--noCsv", "--parameterSet", name],
                                                                     work / "raw"))
                keep("C API host loading only (one step)", _capi(ssp, 0.01, work)[0])
    steps = {n: int(round(experiment(n).duration / 0.01)) for n in EXPERIMENTS}
    best = {k: min(v) for k, v in rows.items()}
    print(f"co-simulation masters, 10 ms step, best of {args.repeat}: wall time [s] (real-time factor)")
    width = max(len(m) for m, _ in rows)
    print(f"{'master':<{width}}  " + "  ".join(f"{n + f' ({experiment(n).duration:g} s)':>22}" for n in EXPERIMENTS))
    for m in dict.fromkeys(m for m, _ in rows):
        print(f"{m:<{width}}  " + "  ".join(f"{best[(m, n)]:9.3f} (RTF {experiment(n).duration / best[(m, n)]:5.0f})"
                                            for n in EXPERIMENTS))
    load = {"Ecos": "Ecos loading only (--noCsv, 0.1 s)", "C API": "C API host loading only (one step)"}
    print("\nthe master's own cost per step [us]: (wall - its loading - the fmpy master's wall) / steps; the fmpy "
          "master's wall is the FMUs' own cost")
    for m in dict.fromkeys(m for m, _ in rows):
        if "loading" in m or m.startswith("fmpy"):
            continue
        base = next((v for k, v in load.items() if m.startswith(k)), None)
        cells = []
        for n in EXPERIMENTS:
            own = best[(m, n)] - (best[(base, n)] if base else 0.0) - best[("fmpy (in process)", n)]
            cells.append(f"{own / steps[n] * 1e6:+8.1f}")
        print(f"  {m:<{width}}  " + "  ".join(f"{c:>22}" for c in cells))
    print("\npeak |rope.y_mid| [m]:")
    for (m, n), p in sorted(peaks.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        print(f"  {n:<18} {m:<{width}} {p:.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
