"""The ElevatorDrive's communication step: the native FMU, another build of it, and the pythonfmu fast path.

    python benchmarks/bench_native_drive.py [--native build/fmu-native/ElevatorDrive.fmu]
        [--before OTHER/ElevatorDrive.fmu] [--python build/fmu/ElevatorDrive.fmu] [--steps 200000] [--repeats 5]

Times fmi2DoStep over ``--steps`` 10 ms steps from a compiled loop (numba calls the FMU's C functions: no
Python per step), the FMUs alternately, best of ``--repeats``, and prints microseconds per step and the ratios
to the native FMU, for two runs:

- **no command**: up-5's run (parked false) and back at rest, command.l 0 throughout: what a drive step costs
  when there is nothing to plan (``--before``, e.g. a native drive built from an older library, compares
  builds; it runs only this one);
- **commands**: command.l changed every 1000 steps between two landings, so that the drive plans a run (or
  re-plans, or defers) every 10 s: the native drive and the pythonfmu drive, both planning in compiled code
  (the pythonfmu one stays on its fast path: its fmu.python_steps is printed).

Build first: ``python build_fmu.py`` and ``python build_fmu.py --native``.
"""
from __future__ import annotations

import argparse
import ctypes
import time
from pathlib import Path

import numpy as np
from numba import njit

from elevator_sway.fmu.master import FMUInstance

ROOT = Path(__file__).resolve().parent.parent


@njit
def _loop(do_step, set_real, component, vr_address, value, value_address, command, every, n, h):
    t = 0.0
    for k in range(n):
        if every > 0 and k % every == 0:
            value[0] = command[(k // every) % command.size]
            if set_real(component, vr_address, 1, value_address) > 1:
                return k
        if do_step(component, t, h, np.int32(1)) > 1:
            return k
        t += h
    return n


def _run(fmu: Path, n: int, every: int) -> tuple[float, int]:
    """Seconds for n steps of ``fmu`` (commands every ``every`` steps, 0: none) and its fmu.python_steps."""
    inst = FMUInstance(fmu, "drive", logging=False)
    try:
        inst.initialise(0.0, {"parked": False})
        component = int(ctypes.cast(inst.fmu.component, ctypes.c_void_p).value)
        vr = inst.value_references(("command.l",))
        commands = np.array([17.4, 167.4, 92.4, 167.4])  # landings 51, 1, 26, 1 of the default building
        step, set_real = inst.address_call("fmi2DoStep"), inst.address_call("fmi2SetReal")
        t0 = time.perf_counter()
        value = np.zeros(1)
        done = _loop(step, set_real, component, vr.ctypes.data, value, value.ctypes.data, commands, every, n, 0.01)
        elapsed = time.perf_counter() - t0
        if done != n:
            raise RuntimeError(f"{fmu}: step {done} failed: {inst.last_error()}")
        python_steps = inst.fmu.getInteger([inst.variables["fmu.python_steps"].valueReference])[0]
        return elapsed, int(python_steps)
    finally:
        inst.free()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--native", default=str(ROOT / "build" / "fmu-native" / "ElevatorDrive.fmu"))
    parser.add_argument("--before", default=None, help="another native ElevatorDrive.fmu (run without commands)")
    parser.add_argument("--python", default=str(ROOT / "build" / "fmu" / "ElevatorDrive.fmu"))
    parser.add_argument("--steps", type=int, default=200000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    for label, every, fmus in (("no command", 0, {"native": args.native, "before": args.before,
                                                  "pythonfmu": args.python}),
                               ("commands every 10 s", 1000, {"native": args.native, "pythonfmu": args.python})):
        fmus = {k: Path(v) for k, v in fmus.items() if v}
        for path in fmus.values():
            _run(path, 2000, every)  # warm: the loop compiled, the FMU's libraries loaded
        best = {k: float("inf") for k in fmus}
        python_steps = {}
        for _ in range(args.repeats):
            for name, path in fmus.items():
                elapsed, python_steps[name] = _run(path, args.steps, every)
                best[name] = min(best[name], elapsed)
        print(f"{label}: {args.steps} steps of 10 ms, best of {args.repeats}")
        for name in fmus:
            print(f"  {name:10s} {1e6 * best[name] / args.steps:7.3f} us/step  "
                  f"({best[name] / best['native']:.2f}x native)  fmu.python_steps {python_steps[name]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
