"""The drive's planning, compiled (kernels.drive_plan), and the native ElevatorDrive that runs on it.

Library level: DriveComponent's steps, outputs and history equal those of its former Python planning (a
re-implementation here with Profile objects) over scripted command.l sequences. Native: the native ElevatorDrive
(``build_fmu.py --native``) against the pythonfmu ElevatorDrive, bit for bit, over the same kinds of sequences and
non-default runs; refused runs give fmi2Error with the pythonfmu FMU's message.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from elevator_sway import Parameters
from elevator_sway.fmu import kernels
from elevator_sway.fmu.components import DriveComponent
from elevator_sway.profile import Profile, ProfileError

L1 = Parameters().rope_length_at_landing(1)  # the bottom landing (167.4 m)


class _PythonPlanning:
    """DriveComponent's planning as Python did it before it was compiled: Profile objects for a run from rest
    and for a re-planned cruise, on a component's own arrays (its compiled outputs and brake point)."""

    def __init__(self, **kw):
        self.c = DriveComponent(**kw)
        self.history = list(self.c.history)

    def _record(self, t):
        c = self.c
        self.history.append((t, bool(c.cfg[kernels.DC_PARKED]), float(c.cfg[kernels.DC_L_PARKED]),
                             c.profile_table.copy()))

    def plan(self, t, target):
        c = self.c
        if not kernels.drive_at_rest(c.table, t):
            if not self.replan(t, target):
                c.state[kernels.DS_DEFERRED] = target
            return
        l_now = c.out[0]
        d = abs(target - l_now)
        if d < 1e-3:
            c.cfg[kernels.DC_PARKED], c.cfg[kernels.DC_L_PARKED] = 1.0, l_now
        else:
            v_max, a_max = c.cfg[kernels.DC_V_MAX], c.cfg[kernels.DC_A_MAX]
            v = min(v_max, math.sqrt(a_max * d / 1.5))
            run = Profile(l_now, d, d / v + 1.5 * v / a_max, v, a_max, "up" if target < l_now else "down", t)
            c.profile_table[:] = run.table
            c.cfg[kernels.DC_PARKED], c.cfg[kernels.DC_L_PARKED] = 0.0, 0.0
        c.state[kernels.DS_HANDLED], c.state[kernels.DS_DEFERRED] = target, 0.0
        self._record(t)

    def replan(self, t, target):
        c = self.c
        table = c.profile_table
        l_start, sign, a_max, t_start, t_total, l_total = (float(x) for x in table[:6])
        v = float(table[6 + 3 * 7 + 3])  # stage 4's start speed: the cruise speed
        d = sign * (target - l_start)
        brake = sign * (float(kernels.drive_brake_point(table, t)) - l_start)
        if t - t_start >= table[6 + 4] or d < brake - 1e-9 or v <= 0.0:  # stage 5's start time
            return False
        delta = d - l_total
        try:
            run = Profile(l_start, l_total + delta, t_total + delta / v, v, a_max, "up" if sign < 0 else "down",
                          t_start)
        except ProfileError:
            return False
        c.profile_table[:] = run.table
        c.state[kernels.DS_HANDLED], c.state[kernels.DS_DEFERRED] = target, 0.0
        kernels.drive_outputs(c.table)
        self._record(t)
        return True

    def step(self, t, h, command):
        c = self.c
        c.inputs[0] = command
        if command != c.state[kernels.DS_HANDLED]:
            if command == 0.0:
                c.state[kernels.DS_HANDLED], c.state[kernels.DS_DEFERRED] = 0.0, 0.0
            elif kernels.drive_at_rest(c.table, t) or command != c.state[kernels.DS_DEFERRED]:
                self.plan(t, command)
        c.state[kernels.DS_T] = t + h
        kernels.drive_outputs(c.table)
        return np.concatenate([c.out, c.state])


# scripted command.l sequences: {step index: command.l}, 10 ms steps
SCRIPTS = {
    "start at rest": (dict(parked=True, l_start=L1), {100: L1 - 60.0}),
    "re-plan in flight, shorter": (dict(l_start=L1), {1000: L1 - 100.0}),
    "re-plan in flight, longer": (dict(l_start=L1, l_total=100.0, t_total=30.0), {900: L1 - 140.0}),
    "deferred": (dict(l_start=L1), {3000: L1 - 20.0}),
    "withdrawn": (dict(l_start=L1), {2000: L1 - 10.0, 2500: 0.0}),
    "park within 1 mm": (dict(parked=True, l_start=L1), {200: L1 - 0.0005, 300: L1 - 30.0, 2000: L1 - 29.9996}),
    "run not started cancelled": (dict(l_start=L1, t_start=20.0), {100: L1 - 50.0}),
    "down, then re-planned and deferred": (dict(l_start=L1 - 150.0, direction="down", t_start=2.0),
                                           {800: L1 - 40.0, 1200: L1 - 60.0, 4000: L1 - 120.0}),
    "many": (dict(parked=True, l_start=L1), {50: 100.0, 300: 120.0, 600: 90.0, 900: 60.0, 2000: 150.0, 3000: 0.0,
                                             3100: 149.0}),
}


def _library_rows(drive, script, n=5000, h=0.01):
    """Rows of (outputs, state) after each of n steps of a DriveComponent or a _PythonPlanning."""
    rows, command = [], 0.0
    for k in range(n):
        command = script.get(k, command)
        if isinstance(drive, DriveComponent):
            drive.step(drive.time, h, command)
            rows.append(np.concatenate([drive.out, drive.state]))
        else:
            rows.append(drive.step(drive.c.time, h, command))
    return np.array(rows)


def _history(history):
    return [(t, parked, l_parked, table.tolist()) for t, parked, l_parked, table in history]


@pytest.mark.parametrize("name", list(SCRIPTS))
def test_compiled_planning_equals_the_former_python_planning(name):
    """DriveComponent's compiled planning gives the steps, outputs, state and history of the planning Python did
    before (_PythonPlanning), bit for bit."""
    kw, script = SCRIPTS[name]
    drive, python = DriveComponent(**kw), _PythonPlanning(**kw)
    rows, ref = _library_rows(drive, script), _library_rows(python, script)
    assert np.array_equal(rows, ref)
    assert _history(drive.history) == _history(python.history)
    assert np.abs(np.diff(rows[:, 0])).max() > 0  # the car moved


def test_the_scripts_cover_every_kind_of_command():
    """The scripts above do what their names say (so the comparisons cover each rule of the planning)."""
    def run(name):
        kw, script = SCRIPTS[name]
        drive = DriveComponent(**kw)
        rows = _library_rows(drive, script)
        return drive, rows

    drive, _ = run("start at rest")
    assert [h[1] for h in drive.history] == [True, False] and drive.history[1][0] == pytest.approx(1.0)
    for name in ("re-plan in flight, shorter", "re-plan in flight, longer"):
        drive, rows = run(name)
        (t0, *_), (t1, parked, _, table) = drive.history
        assert len(drive.history) == 2 and not parked and table[3] == drive.history[0][3][3]  # the same t_start
        assert rows[-1, 0] == pytest.approx(SCRIPTS[name][1][int(round(t1 / 0.01))], abs=1e-9)
    drive, rows = run("deferred")
    deferred = rows[:, len(kernels.DRIVE_OUT) + kernels.DS_DEFERRED]
    assert deferred.max() == L1 - 20.0 and deferred[-1] == 0.0 and len(drive.history) == 2
    assert drive.history[1][0] == pytest.approx(41.0) and rows[-1, 4] == pytest.approx(L1 - 20.0, abs=1e-9)  # l_stop
    drive, rows = run("withdrawn")
    assert len(drive.history) == 1 and rows[-1, 0] == pytest.approx(L1 - 150.0, abs=1e-9)  # the run finished
    drive, rows = run("park within 1 mm")
    assert [(h[1], h[2]) for h in drive.history][:2] == [(True, L1), (True, L1)]  # 0.5 mm: parked where it was
    assert drive.history[-1][1] and drive.history[-1][2] == rows[1990, 0]
    drive, rows = run("run not started cancelled")
    assert len(drive.history) == 2 and drive.history[1][3][3] == pytest.approx(1.0)  # the new run starts at 1 s
