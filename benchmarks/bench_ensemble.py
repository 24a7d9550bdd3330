"""Benchmark: N repeats on a 2-worker Dask LocalCluster vs 2 local processes (target <= 1.2x).

Each trial times, on the same spec and seeds,

* ``local``: ``run_ensemble(jobs=2)``: a fresh 2-process pool (spawned
  workers, their imports and numba cache loads included: what
  ``--jobs 2`` costs);
* ``dask cold``: ``run_ensemble(scheduler=...)`` on a fresh
  ``LocalCluster(n_workers=2, threads_per_worker=1)`` (processes, loopback
  TCP), the workers' first import of ``simulate`` included, the cluster's
  own start-up not (``--scheduler`` points at a running cluster);
* ``dask warm``: the same again on the same cluster;

and checks that the three give the same bulk voidages. Trials alternate
local and Dask so that machine noise hits both. Prints medians.

Usage: ``python benchmarks/bench_ensemble.py [--repeats 6] [--trials 3]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time


def bench_spec():
    from simulate import spec_from_dict

    return spec_from_dict({
        "name": "bench", "column": {"diameter_mm": 32, "fill_height_mm": 16},
        "particle": {"shape": "cylinder", "diameter_mm": 4, "length_mm": 4},
        "lattice": {"voxels_per_dp": 12}, "run": {"seed": 11}})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("--trials", type=int, default=3)
    args = ap.parse_args(argv)
    from distributed import LocalCluster

    from simulate import pack
    from simulate import run_ensemble

    spec = bench_spec()
    t0 = time.perf_counter()
    bed = pack(spec, rng=1)
    print(f"one repeat in this process: {time.perf_counter() - t0:.2f} s "
          f"({len(bed.particles)} pellets, {bed.shape} voxels)")
    times: dict[str, list[float]] = {"local": [], "dask_cold": [], "dask_warm": [],
                                     "cluster_start": []}
    cpu: dict[str, list[float]] = {"local": [], "dask_cold": [], "dask_warm": []}
    ref = None
    for trial in range(args.trials):
        t0 = time.perf_counter()
        local = run_ensemble(spec, repeats=args.repeats, jobs=2)
        times["local"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, protocol="tcp",
                          host="127.0.0.1", dashboard_address=None) as cluster:
            times["cluster_start"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            cold = run_ensemble(spec, repeats=args.repeats, scheduler=cluster.scheduler_address)
            times["dask_cold"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            warm = run_ensemble(spec, repeats=args.repeats, scheduler=cluster.scheduler_address)
            times["dask_warm"].append(time.perf_counter() - t0)
        for key, res in (("local", local), ("dask_cold", cold), ("dask_warm", warm)):
            cpu[key].append(sum(r.task_cpu_s for r in res.repeats))
        values = [tuple(r.bulk_voidage for r in res.repeats) for res in (local, cold, warm)]
        if ref is None:
            ref = values[0]
        if any(v != ref for v in values):
            print("MISMATCH: local and Dask repeats differ", values)
            return 1
        print(f"trial {trial}: " + ", ".join(f"{k} {v[-1]:.2f} s" for k, v in times.items())
              + "; task CPU s: " + ", ".join(f"{k} {v[-1]:.2f}" for k, v in cpu.items()),
              flush=True)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.repeats} repeats, medians of {args.trials} trials (same beds everywhere):")
    for k, v in med.items():
        print(f"  {k:13s} {v:7.2f} s")
    for k, v in cpu.items():
        print(f"  {k:13s} task CPU {statistics.median(v):7.2f} s (sum over repeats, on the "
              f"workers: the work itself, unaffected by waiting)")
    cold_ratio = med["dask_cold"] / med["local"]
    warm_ratio = med["dask_warm"] / med["local"]
    print(f"  dask cold / local = {cold_ratio:.2f}, dask warm / local = {warm_ratio:.2f} "
          f"(target <= 1.2: {'met' if cold_ratio <= 1.2 else 'MISSED'} cold, "
          f"{'met' if warm_ratio <= 1.2 else 'MISSED'} warm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
