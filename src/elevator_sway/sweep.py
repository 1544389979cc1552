"""Parameter sweeps on Dask: a grid of cases, one process per case, a tidy table of measures, a cache.

A *case* is a flat dict: ``experiment`` (a named experiment) plus any
:class:`~elevator_sway.parameters.Parameters` field and any scenario setting
(``v_max``, ``direction``, ``landing``, ...). :func:`run_case` runs one and
returns one table row: the case's settings, the measures of
:func:`case_measures`, the wall time, and ``error`` (empty when it ran).
A failing case is a row with its error, never an exception, so a sweep goes on.

Cases run on a Dask cluster: a local one by default (one single-threaded
worker process per core), or any running cluster given by its scheduler
address. Finished rows are cached as JSON under ``OUT/cache/``, keyed on the
case and a hash of the package's sources, so a re-run reuses them and gives
identical numbers.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["parse_grid", "expand_grid", "table2_cases", "run_case", "case_measures", "run_sweep", "code_version",
           "write_table", "warm_up", "table2_figures"]


def _parse_value(text: str) -> Any:
    try:
        number = float(text)
    except ValueError:
        return text
    return int(number) if number.is_integer() and "." not in text and "e" not in text.lower() else number


def parse_grid(spec: str) -> tuple[str, list]:
    """``NAME=start:stop:step`` (inclusive) or ``NAME=v1,v2,...`` -> (name, values)."""
    if "=" not in spec:
        raise ValueError(f"--grid {spec!r}: expected NAME=start:stop:step or NAME=v1,v2,...")
    name, values = (s.strip() for s in spec.split("=", 1))
    if ":" in values:
        parts = values.split(":")
        if len(parts) != 3:
            raise ValueError(f"--grid {spec!r}: a range is start:stop:step")
        start, stop, step = (float(p) for p in parts)
        if step <= 0 or stop < start:
            raise ValueError(f"--grid {spec!r}: need step > 0 and stop >= start")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        vals = [round(start + k * step, 12) for k in range(count)]
        return name, [int(v) if float(v).is_integer() and all(float(p).is_integer() for p in parts) else v
                      for v in vals]
    return name, [_parse_value(v.strip()) for v in values.split(",") if v.strip()]


def expand_grid(grids: dict[str, list], base: dict | None = None) -> list[dict]:
    """The cartesian product of the grids as a list of cases (dicts), each on top of ``base``."""
    names = list(grids)
    cases = []
    for combo in itertools.product(*(grids[n] for n in names)):
        case = dict(base or {})
        case.update(zip(names, combo))
        cases.append(case)
    return cases


def table2_cases() -> list[dict]:
    """The paper's 20 Table 2 runs: cases 1-10, up and down."""
    return [{"experiment": f"table2-{c}-{d}"} for c in range(1, 11) for d in ("up", "down")]


def code_version() -> str:
    """Package version and a hash of its sources: part of every cache key."""
    from . import __version__

    digest = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        digest.update(path.read_bytes())
    return f"{__version__}-{digest.hexdigest()[:16]}"


def case_key(case: dict, version: str) -> str:
    """Cache key of a case; a ground-motion file (``ground_csv``) counts by its content, not only its name."""
    keyed = dict(case)
    path = case.get("ground_csv")
    if path and os.path.isfile(str(path)):
        keyed["ground_csv_sha256"] = hashlib.sha256(Path(str(path)).read_bytes()).hexdigest()
    return hashlib.sha256(json.dumps([keyed, version], sort_keys=True, default=str).encode()).hexdigest()[:32]


def case_measures(result) -> dict[str, float]:
    """Measures of one run: peaks, converging impact measures, ride quality (SI, ride also in milli-g)."""
    from . import measures, ride

    pk = measures.peaks(result)
    imp = measures.impact_measures(result)
    out = {"rope_y_mid_peak": pk["rope.y_mid"], "car_y_peak": pk["car.y"], "car_a_y_peak": pk["car.a_y"]}
    for s in measures.SHOES:
        out[f"F_{s}_peak"] = pk[f"shoe.F_{s}"]
        out[f"F_{s}_lowpass_peak"] = imp[f"shoe.F_lp_{s}"]
        out[f"P_{s}_peak"] = pk[f"plate.P_{s}"]
        out[f"P_{s}_impulse"] = imp[f"plate.impulse_total_{s}"]
        out[f"gap_{s}_min"] = pk[f"plate.gap_{s}"]
    drive = result.scenario.drive
    window = measures.steady_window(result) if hasattr(drive, "times") else None
    out.update(ride.ride_measures(result.time, result["car.a_y"], window))
    if "rope.y_max" in result.columns:  # the rope along its length against the clearance (issue 17)
        c = measures.clearance_measures(result)
        out.update({"rope_y_max_peak": c["rope.y_max"], "rope_x_at_max": c["rope.x_at_max"],
                    "clearance": c["clearance"], "clearance_exceedances": c["rope.exceedances"],
                    "clearance_exceed_time": c["rope.exceed_time"]})
        if c["rope.exceedances"] > 0:  # (a time only when there is one: the table leaves the cell empty)
            out["clearance_first_exceedance"] = c["rope.first_exceedance"]
    out.update(trip_measures(drive))
    if hasattr(drive, "times"):  # a run: the same peaks while the car moves (without the parked start and end)
        moving = measures.moving_mask(result.time, drive)
        for s in measures.SHOES:
            tl, f = measures.low_passed(result, f"shoe.J_{s}")
            out[f"F_{s}_lowpass_peak_moving"] = float(f[measures.moving_mask(tl, drive)].max())
            out[f"gap_{s}_min_moving"] = float(result[f"plate.gap_{s}"][moving].min())
    return out


def trip_measures(drive) -> dict[str, float]:
    """The sway-control operation's measures of an operated run (a drive with the operation's ``log``, e.g.
    :class:`elevator_sway.operation.OperatedDrive`): ``trips``, ``trip_landing`` (the landing the first trip
    sent the car to; 0 if none), ``trip_time`` [s] (the first trip; only if there was one), ``reset_time`` [s]
    (the first reset; only if there was one). Empty for a drive without an operation."""
    log = getattr(drive, "log", None)
    if log is None:
        return {}
    from .operation import SwayOperation

    col = {name: i for i, name in enumerate(SwayOperation.OUTPUTS)}
    tripped = log[:, col["tripped"]] > 0
    first = int(np.argmax(tripped)) if tripped.any() else -1
    resets = np.flatnonzero(np.diff(tripped.astype(int)) < 0) + 1
    out = {"trips": float(log[-1, col["trips"]]),
           "trip_landing": float(log[first, col["command.landing"]]) if first >= 0 else 0.0}
    if first >= 0:  # (times only of what happened: the table leaves the cell empty otherwise)
        out["trip_time"] = float(drive.t[first])
    if resets.size:
        out["reset_time"] = float(drive.t[resets[0]])
    return out


def warm_up() -> None:
    """Load the compiled kernels and the rail model in this process (run once per Dask worker)."""
    from .simulate import simulate

    simulate("stationary-middle", duration=0.05, progress=False)


def _expected_cost(case: dict) -> float:
    """Simulated seconds of a case (to hand the longest cases out first)."""
    from .experiments import QUAKE_RECORD, experiment, is_quake

    try:
        settings = {k: v for k, v in case.items() if k in ("duration", "t_total", "t_rest", "v_max", "a_max",
                                                            "l_total", "direction", "landing")}
        if is_quake(str(case.get("experiment", ""))):  # (not built here: its operation is slow)
            return float(settings.get("duration", QUAKE_RECORD))
        return float(experiment(case["experiment"], **settings).duration)
    except Exception:  # noqa: BLE001 - a broken case fails later, with its message
        return 0.0


def run_case(case: dict, cache_dir: str | None = None, version: str | None = None,
             series_dir: str | None = None) -> dict:
    """Run one case; returns its row (settings + measures + ``wall_time`` [s] + ``error``). Never raises."""
    from .experiments import SETTING_NAMES
    from .parameters import Parameters
    from .simulate import simulate

    version = version or code_version()
    key = case_key(case, version)
    if cache_dir is not None:
        path = Path(cache_dir) / f"{key}.json"
        if path.exists():
            try:
                row = json.loads(path.read_text())
                row["cached"] = True
                return row
            except (OSError, ValueError):
                pass
    row: dict[str, Any] = dict(case)
    _add_settings(row)
    start = time.perf_counter()
    try:
        name = case.get("experiment")
        if not name:
            raise ValueError("a case needs an 'experiment'")
        params = {k: v for k, v in case.items() if k in Parameters.names()}
        settings = {k: v for k, v in case.items() if k in SETTING_NAMES}
        unknown = [k for k in case if k != "experiment" and k not in params and k not in settings]
        if unknown:
            raise ValueError(f"unknown case field(s) {unknown}")
        result = simulate(name, Parameters(**params), progress=False, **settings)
        row.update(case_measures(result))
        if series_dir is not None:
            result.save_csv(Path(series_dir) / f"{key}.csv")
            row["series"] = f"{key}.csv"
        row["error"] = ""
    except Exception as e:  # noqa: BLE001 - a failing case becomes a row, the sweep goes on
        row["error"] = f"{type(e).__name__}: {e}"
    row["wall_time"] = time.perf_counter() - start
    row["cache_key"] = key
    if cache_dir is not None and not row["error"]:
        _atomic_write(Path(cache_dir) / f"{key}.json", json.dumps(row, default=float))
    row["cached"] = False
    return row


def _add_settings(row: dict) -> None:
    """Add the named experiment's own scenario settings (v_max, direction, landing, ...) that the case does not
    set, so that every row says what ran, not only the experiment's name."""
    from .experiments import EXPERIMENTS

    exp = EXPERIMENTS.get(row.get("experiment"))
    if exp is not None:
        for name in exp.uses:
            if name != "duration":
                row.setdefault(name, getattr(exp.settings, name))


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".part")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def run_sweep(cases: list[dict], out: str | os.PathLike, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, series: bool = False, use_cache: bool = True) -> list[dict]:
    """Run cases on Dask (a local cluster unless ``scheduler`` is given); needs the [sweep] extra.

    Parameters
    ----------
    cases : list of dict
        One dict per case: ``experiment`` and any parameters or scenario settings by name, SI units.
    out : str or path-like
        Folder for the case cache (``cache/``), the time series (``series/``) and the table.
    scheduler : str, optional
        Address of a running Dask scheduler.
    workers : int, optional
        Worker processes of the local cluster (default: one per core).
    progress : bool
        Print progress.
    series : bool
        Also keep each case's time series in ``out/series``.
    use_cache : bool
        Reuse the rows of cases already computed by this code version.

    Returns
    -------
    list of dict
        One row per case, in case order: its settings, its measures [SI units, see :func:`column_unit`],
        ``wall_time`` [s] and ``error`` (empty when it ran).
    """
    from dask.distributed import Client, LocalCluster, as_completed

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    version = code_version()
    cache_dir = str(out / "cache") if use_cache else None
    series_dir = str(out / "series") if series else None
    rows: list[dict | None] = [None] * len(cases)
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        client.run(warm_up)  # every worker loads the kernels once, before the cases
        order = sorted(range(len(cases)), key=lambda i: -_expected_cost(cases[i]))  # longest first
        futures = {client.submit(run_case, cases[i], cache_dir, version, series_dir, pure=False): i for i in order}
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(cases), unit="case", desc="sweep")
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                rows[i] = fut.result()
            except Exception as e:  # noqa: BLE001 - a worker lost, not a model error
                rows[i] = dict(cases[i], error=f"{type(e).__name__}: {e}", wall_time=float("nan"), cached=False)
            if bar is not None:
                bar.update(1)
                if rows[i]["error"]:
                    bar.write(f"case {i} {cases[i]} failed: {rows[i]['error']}")
        if bar is not None:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    write_table(rows, out)
    return rows


_MEASURE_UNITS = (("_impulse", "N.s"), ("gap_", "m"), ("a_y_", "m/s2"), ("rope_y_mid", "m"),
                  ("car_y", "m"), ("car_a_y", "m/s2"), ("F_", "N"), ("P_", "N"))


def column_unit(name: str) -> str:
    """SI unit of a sweep-table column ("" for names, flags and counts): parameters and scenario settings as in
    ``elevator-sway params``, measures by their kind (``*_impulse`` N.s, ``gap_*`` m, ``F_*``/``P_*`` N,
    ``a_y_*`` m/s2, ``*_mg`` milli-g), ``wall_time`` s."""
    from .experiments import SETTING_INFO
    from .parameters import parameter_table

    if name == "wall_time":
        return "s"
    units = {r["name"]: r["unit"] for r in parameter_table()}
    if name in units:
        return "" if units[name] == "1" else units[name]
    if name in SETTING_INFO:
        return SETTING_INFO[name][0] if SETTING_INFO[name][0] != "1" else ""
    if name.endswith("_mg"):
        return "milli-g"
    for key, unit in _MEASURE_UNITS:
        if key in name:
            return unit
    return ""


def write_table(rows: list[dict], out: Path) -> Path:
    """The tidy table: one row per case; Parquet if pyarrow is installed, else CSV.

    Units: in Parquet, each field's metadata holds ``unit`` and the schema metadata ``units`` (JSON, column ->
    unit); beside a CSV, ``sweep.units.json`` holds the same mapping (:func:`column_unit`).

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`run_sweep`.
    out : Path
        Folder of the table.

    Returns
    -------
    Path
        ``out/sweep.parquet`` or ``out/sweep.csv``.
    """
    columns: list[str] = []
    for row in rows:
        for k in row:
            if k not in columns:
                columns.append(k)
    units = {c: column_unit(c) for c in columns}
    try:
        import pandas as pd
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = out / "sweep.parquet"
        frame = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
        table = pa.Table.from_pandas(frame, preserve_index=False)
        fields = [f.with_metadata({"unit": units[f.name]}) for f in table.schema]
        schema = pa.schema(fields, metadata={**(table.schema.metadata or {}), b"units": json.dumps(units).encode()})
        tmp = path.with_suffix(".parquet.part")
        pq.write_table(table.cast(schema), tmp)
        os.replace(tmp, path)
        return path
    except ImportError:
        import csv

        path = out / "sweep.csv"
        tmp = path.with_suffix(".csv.part")
        with tmp.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns)
            writer.writeheader()
            for r in rows:
                writer.writerow({c: r.get(c, "") for c in columns})
        _atomic_write(out / "sweep.units.json", json.dumps(units, indent=1) + "\n")
        os.replace(tmp, path)
        return path


def table2_figures(rows: list[dict], out: Path) -> list[Path]:
    """The paper's Figures 17, 18 and 19 and a ride-quality chart from the Table 2 rows.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`run_sweep` over the Table 2 experiments.
    out : Path
        Folder for the PNGs.

    Returns
    -------
    list of Path
        The PNGs written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .profile import TABLE2

    v = np.array([TABLE2[c][0] for c in range(1, 11)])

    def series(key, direction):
        by = {r["experiment"]: r for r in rows if not r.get("error")}
        return np.array([by.get(f"table2-{c}-{direction}", {}).get(key, np.nan) for c in range(1, 11)])

    files = []
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for d, m in (("up", "o-"), ("down", "s--")):
        ax.plot(v, series("rope_y_mid_peak", d), m, label=d)
    ax.set_xlabel("v_max [m/s]")
    ax.set_ylabel("peak rope midpoint [m]")
    ax.set_title("Figure 17: peak rope midpoint displacement", fontsize=10)
    ax.legend()
    ax.grid(alpha=0.3)
    files.append(out / "figure17_rope.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    for number, key, label, scale in (
            (18, "F_{}_lowpass_peak_moving", "peak contact force while moving\n(20 Hz low-pass) [N]", 1.0),
            (19, "gap_{}_min_moving", "minimum plate gap while moving [mm]\n(< 0: plate on the rail)", 1e3)):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True, sharey=True)
        for ax, d in zip(axes, ("up", "down")):
            for s in ("UL", "UR", "LL", "LR"):
                ax.plot(v, scale * np.asarray(series(key.format(s), d), dtype=float), "o-", label=s)
            ax.set_title(f"Figure {number}: {d}", fontsize=10)
            ax.set_xlabel("v_max [m/s]")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel(label)
        axes[0].legend()
        files.append(out / f"figure{number}_{'force' if number == 18 else 'plate'}.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for d, m in (("up", "o-"), ("down", "s--")):
        ax.plot(v, series("a_y_a95_pp_Wd_mg", d), m, label=f"A95 p-p, {d}")
        ax.plot(v, series("a_y_max_pp_Wd_mg", d), m, alpha=0.5, label=f"max p-p, {d}")
    ax.set_xlabel("v_max [m/s]")
    ax.set_ylabel("car lateral acceleration, Wd weighted [milli-g]")
    ax.set_title("Ride quality (ISO 18738-1, cruise window)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    files.append(out / "ride_quality.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files
