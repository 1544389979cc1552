"""The Python API: run a named experiment or any scenario, get the time series back.

>>> import elevator_sway as es
>>> res = es.simulate("stationary-bottom", es.Parameters(A_roof=0.05), duration=20)
>>> res["rope.y_mid"].max()          # doctest: +SKIP
>>> df = res.to_dataframe()           # needs pandas
"""
from __future__ import annotations

import os
import tempfile
import time as _time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import measures
from .csvtext import write_rows
from .experiments import Scenario, experiment
from .parameters import Parameters
from .solver import COLUMNS, K_NSTEPS, UNITS, Solver

__all__ = ["simulate", "simulate_to_csv", "Result", "atomic_csv"]


@contextmanager
def atomic_csv(path: str | os.PathLike, columns: list[str]):
    """Write a CSV atomically: yields a text file (header row already written) under a temporary name beside
    ``path``, renamed to ``path`` when the block ends normally and removed when it raises, so no truncated
    file ever appears under the final name. The file gets the mode a plain ``open()`` would give it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600
        with os.fdopen(fd, "w") as fh:
            fh.write(",".join(columns) + "\n")
            yield fh
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@dataclass
class Result:
    """Time series of one run: ``result[name]`` is the column ``name`` (see :data:`elevator_sway.solver.COLUMNS`).

    :func:`simulate` builds it; the constructor's arguments are its attributes.

    Parameters
    ----------
    data : array of float
        (n_samples, n_columns) records in SI units, one row per output interval, the first at t = 0.
    params : Parameters
        The parameters of the run.
    scenario : Scenario
        What drove it.
    wall_time : float
        Wall-clock time the run took [s].
    dt_max : float
        Stability bound of the whole run [s].
    dt_limiter : str
        What sets ``dt_max`` (e.g. "retainer-plate contact").
    dt : float
        Smallest Zhai step used [s].
    steps : int
        Full steps taken (breakpoint splits add the last value of ``solver.splits``).
    peaks_all : dict, optional
        Streamed runs: column name -> (min, max) over every row written [SI unit of the column].
    rows_written : int
        Streamed runs: rows in the CSV.
    columns : list of str
        Column names (default :data:`~elevator_sway.solver.COLUMNS`).
    units : list of str
        Their SI units.
    """

    data: np.ndarray
    params: Parameters
    scenario: Scenario
    wall_time: float = 0.0
    dt_max: float = float("nan")
    dt_limiter: str = ""
    dt: float = float("nan")
    steps: int = 0
    peaks_all: dict | None = None   # streamed runs: (min, max) of every column over all rows
    rows_written: int = 0           # streamed runs: rows in the CSV
    columns: list[str] = field(default_factory=lambda: list(COLUMNS))
    units: list[str] = field(default_factory=lambda: list(UNITS))

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self["time"]

    @property
    def name(self) -> str:
        """The scenario's name (used for output file names)."""
        return self.scenario.name

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time."""
        return (self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else float("inf")

    def to_dataframe(self):
        """The records as a table; needs pandas.

        Returns
        -------
        pandas.DataFrame
            One column per name of ``columns`` (SI units), ``time`` [s] among them, a plain integer index.
        """
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_dataframe needs pandas: pip install pandas") from e
        return pd.DataFrame(self.data, columns=self.columns)

    def peaks(self) -> dict[str, float]:
        """Peak values of the main outputs.

        Returns
        -------
        dict
            Output name -> its peak [SI unit of the output] (see :func:`elevator_sway.measures.peaks`).
        """
        return measures.peaks(self)

    def save_csv(self, path: str | os.PathLike) -> Path:
        """Write all columns to a CSV file, atomically (a temporary file, then a rename).

        Parameters
        ----------
        path : str or path-like
            The CSV to write: a header row of the column names, then the records in SI units as ``%.9g``.

        Returns
        -------
        Path
            ``path``.
        """
        with atomic_csv(path, self.columns) as fh:
            write_rows(fh, self.data)
        return Path(path)

    def plot(self, path: str | os.PathLike | None = None, note: str | None = None):
        """Rope midpoint, upper-left shoe force and plate gap against time (paper Figs 9-12, 14-16).

        Parameters
        ----------
        path : str or path-like, optional
            A PNG to write (drawn without pyplot); without it the figure is drawn through pyplot (notebooks).
        note : str, optional
            A second line for the title.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from .plot import plot_result

        return plot_result(self, path, note)


def _prepare(scenario, params, duration, settings):
    params = params or Parameters()
    if isinstance(scenario, str):
        if duration is not None:
            settings["duration"] = duration
        scenario = experiment(scenario, params, **settings)
    elif settings:
        raise TypeError("scenario settings apply to named experiments only; build the Scenario with them instead")
    elif duration is not None:
        scenario = Scenario(scenario.sway, scenario.drive, float(duration), scenario.actuator, scenario.name,
                            scenario.description, scenario.feedback)
    return scenario, params


def _progress_bar(scenario, progress):
    if progress is False:
        return None
    from tqdm import tqdm

    # the rate always as simulated seconds per wall second (tqdm's own format turns it over below 1)
    return tqdm(total=round(scenario.duration, 3), unit="s sim", delay=2.0, desc=scenario.name, leave=False,
                disable=progress is None and not _stderr_is_tty(),
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated "
                           "[{elapsed}<{remaining}, {rate_noinv_fmt}]")


def simulate(scenario: str | Scenario = "stationary-bottom", params: Parameters | None = None, *,
             duration: float | None = None, progress: bool | None = None, **settings: Any) -> Result:
    """Run the coupled model.

    Parameters
    ----------
    scenario : str or Scenario
        A named experiment (see :func:`elevator_sway.experiments.experiment_names`)
        or a :class:`~elevator_sway.experiments.Scenario` built from any sway
        signal and drive.
    params : Parameters, optional
        Model parameters (default: Table 1).
    duration : float, optional
        Simulated time [s]; default the experiment's own.
    progress : bool, optional
        Show a progress bar once a run has taken 2 s of wall time (default: only on a terminal).
    **settings
        Scenario settings of a named experiment (``landing``, ``v_max`` [m/s], ``direction``, ...; see
        :func:`elevator_sway.experiments.setting_table`).

    Returns
    -------
    Result
        The records of every output interval (SI units), with the run's step and timing.
    """
    scenario, params = _prepare(scenario, params, duration, settings)
    t0 = 0.0
    start = _time.perf_counter()
    inp0 = scenario.inputs(np.array([t0]))[0]
    solver = Solver(params, float(inp0[2]), scenario.l_range, t0=t0, inputs0=inp0, feedback=scenario.feedback)
    bar = _progress_bar(scenario, progress)
    last = [t0]

    def tick(t: float) -> None:
        if bar is not None:
            bar.update(round(t - last[0], 3))
            last[0] = t

    try:
        rows = solver.run(t0 + scenario.duration, scenario.inputs, on_chunk=tick)
    finally:
        if bar is not None:
            bar.close()
    _warn_unconverged(solver)
    data = np.vstack([solver.initial_record[None, :], rows])
    return Result(data, params, scenario, _time.perf_counter() - start, solver.dt_max, solver.dt_limiter, solver.dt,
                  int(solver.carry[K_NSTEPS]))


def simulate_to_csv(path: str | os.PathLike, scenario: str | Scenario = "stationary-bottom",
                    params: Parameters | None = None, *, duration: float | None = None,
                    progress: bool | None = None, piece: float = 10.0, keep_rows: int = 20000,
                    **settings: Any) -> Result:
    """Run and stream the records to a CSV piece by piece: memory stays flat for any duration.

    The file is written to a temporary name and renamed when complete, so an
    interrupted run never leaves a truncated CSV under the final name; its
    content is byte for byte what :meth:`Result.save_csv` writes.

    Parameters
    ----------
    path : str or path-like
        The CSV to write.
    scenario, params, duration, progress, **settings
        As for :func:`simulate`.
    piece : float
        Simulated time [s] computed and written at a time.
    keep_rows : int
        About how many rows the returned result keeps (for plots).

    Returns
    -------
    Result
        Every k-th row only (at most about ``keep_rows``), with ``peaks_all`` set to each column's (min, max)
        over every row [SI units] and ``rows_written``.
    """
    scenario, params = _prepare(scenario, params, duration, settings)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    start = _time.perf_counter()
    inp0 = scenario.inputs(np.array([0.0]))[0]
    solver = Solver(params, float(inp0[2]), scenario.l_range, inputs0=inp0, feedback=scenario.feedback)
    total_rows = int(round(scenario.duration / params.output_interval)) + 1
    stride = max(1, total_rows // keep_rows)
    kept = [solver.initial_record[None, :]]
    high = solver.initial_record.copy()
    low = solver.initial_record.copy()
    bar = _progress_bar(scenario, progress)
    written = 1
    try:
        with atomic_csv(path, COLUMNS) as fh:
            write_rows(fh, solver.initial_record[None, :])
            while solver.time < scenario.duration - 0.5 * params.output_interval:
                rows = solver.run(min(scenario.duration, solver.time + piece), scenario.inputs)
                write_rows(fh, rows)
                np.maximum(high, rows.max(axis=0), out=high)
                np.minimum(low, rows.min(axis=0), out=low)
                index = written + np.arange(rows.shape[0])
                kept.append(rows[index % stride == 0])
                written += rows.shape[0]
                if bar is not None:
                    bar.update(round(piece, 3))
    finally:
        if bar is not None:
            bar.close()
    _warn_unconverged(solver)
    result = Result(np.vstack(kept), params, scenario, _time.perf_counter() - start, solver.dt_max,
                    solver.dt_limiter, solver.dt, int(solver.carry[K_NSTEPS]))
    result.peaks_all = {name: (float(low[i]), float(high[i])) for i, name in enumerate(COLUMNS)}
    result.rows_written = written
    return result


def _warn_unconverged(solver: Solver) -> None:
    """Say so if the coupled shoe solve stopped unconverged in any step of the run (it is not silent)."""
    from .shoe import PAIR_ITERATIONS

    n = solver.unconverged_steps
    if n:
        warnings.warn(f"in {n} accepted steps the coupled solve of a rail's two shoes (shoe.solve_pair) stopped after "
                      f"{PAIR_ITERATIONS} branch updates without consistent branches; those steps used its last "
                      "iterate", RuntimeWarning, stacklevel=3)


def _stderr_is_tty() -> bool:
    import sys

    try:
        return sys.stderr.isatty()
    except Exception:  # noqa: BLE001
        return False
