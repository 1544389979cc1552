"""Sweep speed: the 20 Table 2 runs (ten speeds, up and down) serially in this process and on a local Dask
cluster (one single-threaded worker process per core), side by side. Prints the times and the speed-up
(targets: speed-up >= 1.7 on 2 cores, whole sweep under 10 s). No cache: every case is computed.

    python benchmarks/bench_sweep.py
"""
from __future__ import annotations

import os
import tempfile
import time

from dask.distributed import Client, LocalCluster

from elevator_sway import sweep


def main() -> None:
    cases = sweep.table2_cases()
    version = sweep.code_version()
    sweep.run_case({"experiment": "up-5", "duration": 1.0}, version=version)  # warm this process
    t0 = time.perf_counter()
    serial = [sweep.run_case(c, version=version) for c in cases]
    t_serial = time.perf_counter() - t0
    simulated = sum(float(r.get("wall_time", 0)) for r in serial)

    workers = os.cpu_count() or 1
    t1 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.run(sweep.warm_up)  # each worker loads the kernels once, as this process did above
        t_start = time.perf_counter() - t1
        t2 = time.perf_counter()
        order = sorted(range(len(cases)), key=lambda i: -sweep._expected_cost(cases[i]))  # longest first
        futures = {i: client.submit(sweep.run_case, cases[i], None, version, pure=False) for i in order}
        parallel = [futures[i].result() for i in range(len(cases))]
        t_dask = time.perf_counter() - t2
    t_total = time.perf_counter() - t1
    same = all(a[k] == b[k] for a, b in zip(serial, parallel) for k in a if k not in ("wall_time", "cached"))
    with tempfile.TemporaryDirectory() as out:
        t3 = time.perf_counter()
        sweep.run_sweep(cases, out, progress=False, use_cache=False)
        t_cli = time.perf_counter() - t3
    print(f"20 Table 2 runs (~1,200 s simulated), {workers} cores")
    print(f"  serial, one process:          {t_serial:6.2f} s (sum of case wall times {simulated:.2f} s)")
    print(f"  Dask local cluster:           {t_dask:6.2f} s compute + {t_start:.2f} s cluster start and worker "
          f"warm-up = {t_total:.2f} s")
    print(f"  speed-up (compute):           {t_serial / t_dask:6.2f}x   (target >= 1.7)")
    print(f"  speed-up (with cluster start):{t_serial / t_total:6.2f}x")
    print(f"  run_sweep end to end (table): {t_cli:6.2f} s   (target < 10 s)")
    print(f"  Dask rows equal serial rows bit for bit: {same}")


if __name__ == "__main__":
    main()
