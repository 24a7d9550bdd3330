"""Speed and memory of ``simulate.pack`` (DigiPac and DigiCGP): a benchmark, not a test.

Every run is a fresh child process (so its peak memory is its own, from
``resource.getrusage``), after one warm-up run that loads the compiled
kernels. Reported: wall and CPU seconds (median of the repeats), peak RSS,
the pellet count and the bulk voidage reached (``compare.bulk_voidage``):
a speed figure means nothing without the voidage it reached.

Usage::

    python benchmarks/bench_pack.py --quick                  # paper beds only, 3 runs each
    python benchmarks/bench_pack.py --quick --threads 1 --against OTHER/python
    python benchmarks/bench_pack.py --cli --against OTHER/python   # `bedscan simulate`, default options
    python benchmarks/bench_pack.py --threads-scaling        # TA2 DigiCGP, 1 and 2 threads
    python benchmarks/bench_pack.py --scaling --plot scaling.png   # industrial bed, growth of time
    python benchmarks/bench_pack.py --industrial --log LOG.jsonl   # the whole industrial bed once
    python benchmarks/bench_pack.py --cli --against OLD/python --spec-dir OLD/data/beds

``--against`` names the Python of another installation (for example a
virtual environment of an older commit): each case then runs on both,
interleaved run by run, and the ratios are printed. On a shared machine
the timings are pessimistic; CPU time is the steadier figure, and the load
(``os.getloadavg``) is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, sys, time
from simulate import load_spec, pack, spec_with
import compare
args = json.loads(sys.argv[1])
spec = load_spec(args["spec"])
for name, value in args["set"].items():
    spec = spec_with(spec, name, value)
import inspect
kw = {}
if args["threads"] is not None and "threads" in inspect.signature(pack).parameters:
    kw["threads"] = args["threads"]      # an engine without threads runs on one
t, c = time.perf_counter(), time.process_time()
bed = pack(spec, algorithm=args["algorithm"], rng=args["seed"], **kw)
wall, cpu = time.perf_counter() - t, time.process_time() - c
bv = compare.bulk_voidage(bed)
counters = bed.provenance["settling"]["counters"]
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "pellets": len(bed.particles),
                  "voidage": bv.voidage, "attempts": counters["attempts"],
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


LOGGED = r"""
import json, resource, sys, time
from simulate import load_spec, pack
import compare
args = json.loads(sys.argv[1])
spec = load_spec(args["spec"])
t0, c0 = time.perf_counter(), time.process_time()
last = [None]
with open(args["log"], "w") as log:
    def progress(p):
        row = {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0,
               "poured": p.poured, "batch": p.batch, "stage": p.stage, "attempts": p.attempts,
               "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        if last[0] is None or row["batch"] != last[0]["batch"] or row["wall"] - last[0]["wall"] > 20:
            log.write(json.dumps(row) + "\n")
            log.flush()
            last[0] = row
    bed = pack(spec, algorithm=args["algorithm"], rng=1, progress=progress)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    log.write(json.dumps({"wall": wall, "cpu": cpu, "poured": len(bed.particles),
                          "batch": -1, "stage": "done", "attempts": None,
                          "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}) + "\n")
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "pellets": len(bed.particles),
                  "voidage": compare.bulk_voidage(bed).voidage,
                  "attempts": bed.provenance["settling"]["counters"]["attempts"],
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def industrial(args: argparse.Namespace) -> None:
    """The industrial bed once, default threads, with a progress log: totals, peak
    memory, and the growth of time with pellets, both as the cumulative time to
    have poured N pellets and as the time per handful against the pellets
    already in the bed (a step that revisited every pellet would make the
    latter grow)."""
    algo = args.algorithms[-1]
    log_path = Path(args.log or "industrial_progress.jsonl").resolve()
    arg = json.dumps({"spec": str(ROOT / "data/beds/industrial.toml"), "algorithm": algo,
                      "log": str(log_path)})
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-c", LOGGED, arg], cwd=tmp, check=True,
                             capture_output=True, text=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    print(HEADER)
    print(row(f"industrial {algo}", r), flush=True)
    growth(log_path, r["pellets"], r["cpu_s"], args.plot)


def growth(log_path: Path, pellets: int | None = None, cpu_s: float | None = None,
           plot: str | None = None) -> None:
    """Growth of time with pellets from a progress log of ``--industrial``:
    the cumulative CPU time to have poured N pellets, and the CPU time of each
    handful against the pellets already in the bed."""
    rows = [json.loads(line) for line in Path(log_path).read_text().splitlines()
            if line.strip().startswith("{")]
    done = [x for x in rows if x.get("stage") == "done"]
    if pellets is None and done:
        pellets, cpu_s = done[-1]["poured"], done[-1]["cpu"]
    # each handful: from the first log row of its batch (just poured) to the first
    # row of the next; the log writes a row at every change of batch
    firsts: dict[int, dict] = {}
    for x in rows:
        if x["batch"] > 0 and x["batch"] not in firsts:
            firsts[x["batch"]] = x
    bs = sorted(firsts)
    marks = [(firsts[b]["poured"], firsts[b]["cpu"]) for b in bs]
    if pellets is not None and cpu_s is not None:
        marks.append((pellets, cpu_s))
    n = [marks[i][0] for i in range(len(marks) - 1)]         # pellets once handful i is in
    c = [marks[i + 1][1] for i in range(len(marks) - 1)]     # CPU once it has settled
    per = [(n[i], marks[i + 1][1] - marks[i][1]) for i in range(len(n))
           if marks[i + 1][1] > marks[i][1]]
    for lo in (0, 2000):
        k = [i for i in range(len(n)) if n[i] >= lo and c[i] > 0]
        if len(k) > 2:
            print(f"cumulative CPU ~ pellets^{slope([n[i] for i in k], [c[i] for i in k]):.2f} "
                  f"(pellets >= {lo})")
    late = [p for p in per if p[0] >= 2000]
    if len(late) > 2:
        print(f"CPU per handful ~ (pellets already poured)^"
              f"{slope([p[0] for p in late], [p[1] for p in late]):.2f} beyond 2,000 pellets; "
              f"median {statistics.median(p[1] for p in late):.1f} s per handful")
    print(f"progress log: {log_path}")
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
        ax[0].loglog(n, c, "o-", ms=3, label="CPU to have poured N pellets")
        ax[0].loglog(n, [c[-1] * (v / n[-1]) ** 1.1 for v in n], ":", color="grey",
                     label="pellets^1.1")
        ax[0].set(xlabel="pellets poured", ylabel="CPU seconds (both threads)",
                  title="cumulative time")
        ax[0].legend()
        ax[1].plot([p[0] for p in per], [p[1] for p in per], "o", ms=3)
        ax[1].set(xlabel="pellets already poured", ylabel="CPU seconds",
                  title="time per handful", ylim=(0, None))
        fig.tight_layout()
        fig.savefig(plot, dpi=100)
        print(f"plot: {plot}")


def run_one(spec: str, algorithm: str, seed: int, overrides: dict | None = None,
            python: str = sys.executable, threads: int | None = None) -> dict:
    """Pack once in a fresh process of ``python``; returns its measurements."""
    arg = json.dumps({"spec": str(ROOT / spec), "algorithm": algorithm, "seed": seed,
                      "set": overrides or {}, "threads": threads})
    # a neutral working directory: `python -c` puts it first on sys.path, and
    # each Python must import its own installation's packages
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([python, "-c", CHILD, arg], cwd=tmp, check=True,
                             capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def spec_file(args: argparse.Namespace, bed: str) -> str:
    """The spec of a paper bed: ``data/beds`` of this checkout, or ``--spec-dir``
    (for example an older checkout's specs, which an older engine can read)."""
    folder = Path(args.spec_dir) if args.spec_dir else ROOT / "data" / "beds"
    return str(folder / f"{bed}.toml")


def run_cli(spec: str, algorithm: str, python: str) -> dict:
    """``bedscan simulate SPEC --algorithm A`` with default options, in ``python``: wall
    seconds of the whole command and the CPU seconds of the child."""
    import resource
    import time

    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run([python, "-m", "bedscan", "simulate", str(ROOT / spec), "--algorithm",
                        algorithm, "--out", os.path.join(tmp, "bed.tif"), "--quiet"],
                       cwd=tmp, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu}


def med(runs: list[dict]) -> dict:
    out = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    if "voidage" in runs[0]:
        out["voidage_sd"] = statistics.stdev(r["voidage"] for r in runs) if len(runs) > 1 else 0.0
    out["n"] = len(runs)
    return out


def slope(x: list[float], y: list[float]) -> float:
    """Least-squares exponent b of y = a x^b."""
    lx = [math.log(v) for v in x]
    ly = [math.log(v) for v in y]
    mx, my = statistics.fmean(lx), statistics.fmean(ly)
    return (sum((a - mx) * (b - my) for a, b in zip(lx, ly))
            / sum((a - mx) ** 2 for a in lx))


def row(label: str, r: dict) -> str:
    return (f"{label:<34} {r['pellets']:>7.0f} {r['wall_s']:>8.1f} {r['cpu_s']:>8.1f} "
            f"{r['attempts'] / 1e6:>8.2f} {1e6 * r['cpu_s'] / r['attempts']:>7.2f} "
            f"{r['peak_mb']:>8.0f} {r['voidage']:>8.4f}")


HEADER = (f"{'case':<34} {'pellets':>7} {'wall s':>8} {'cpu s':>8} {'M att.':>8} "
          f"{'us/att':>7} {'peak MB':>8} {'voidage':>8}")


def load() -> str:
    return "load average %.2f %.2f %.2f" % os.getloadavg()


def paper_beds(args: argparse.Namespace) -> None:
    engines = [("this", sys.executable)] + ([("against", args.against)] if args.against else [])
    print(f"paper beds at 16 voxels per dp, median of {args.repeats} runs, threads "
          f"{args.threads if args.threads else 'default'}; engines: "
          + ", ".join(f"{n} = {p}" for n, p in engines))
    print(HEADER)
    medians = {}
    for algo in args.algorithms:
        for bed in args.beds:
            runs: dict[str, list] = {n: [] for n, _ in engines}
            for seed in range(1, args.repeats + 1):
                for name, py in engines:          # interleaved, run by run
                    runs[name].append(run_one(spec_file(args, bed), algo, seed, None, py,
                                              args.threads))
            for name, _ in engines:
                r = medians[(name, algo, bed)] = med(runs[name])
                print(row(f"{bed} {algo} [{name}]", r) + f"  (sd {r['voidage_sd']:.4f})",
                      flush=True)
    for name, _ in engines:
        if "digipac" in args.algorithms and "digicgp" in args.algorithms:
            for bed in args.beds:
                ratio = medians[(name, "digicgp", bed)]["cpu_s"] / medians[(name, "digipac", bed)]["cpu_s"]
                print(f"[{name}] {bed}: DigiCGP / DigiPac CPU time = {ratio:.2f}")
    if args.against:
        for algo in args.algorithms:
            for bed in args.beds:
                a, b = medians[("against", algo, bed)], medians[("this", algo, bed)]
                print(f"{bed} {algo}: against / this = {a['cpu_s'] / b['cpu_s']:.2f} (CPU), "
                      f"{a['wall_s'] / b['wall_s']:.2f} (wall)")


def cli(args: argparse.Namespace) -> None:
    engines = [("this", sys.executable)] + ([("against", args.against)] if args.against else [])
    print(f"`bedscan simulate SPEC --algorithm A` with default options, median of "
          f"{args.repeats} runs, interleaved; specs from "
          f"{args.spec_dir or ROOT / 'data' / 'beds'}")
    for algo in args.algorithms:
        for bed in args.beds:
            runs: dict[str, list] = {n: [] for n, _ in engines}
            for _ in range(args.repeats):
                for name, py in engines:
                    runs[name].append(run_cli(spec_file(args, bed), algo, py))
            m = {n: med(runs[n]) for n in runs}
            text = "; ".join(f"[{n}] wall {m[n]['wall_s']:.1f} s (runs "
                             + ", ".join(f"{r['wall_s']:.1f}" for r in runs[n])
                             + f"), CPU {m[n]['cpu_s']:.1f} s" for n in runs)
            if args.against:
                text += f"; wall ratio against / this = {m['against']['wall_s'] / m['this']['wall_s']:.2f}"
            print(f"{bed} {algo}: {text}", flush=True)


def threads_scaling(args: argparse.Namespace) -> None:
    counts = [1, 2]
    print(f"TA2 DigiCGP, threads {counts}, interleaved, median of {args.repeats} runs")
    runs: dict[int, list] = {t: [] for t in counts}
    for seed in range(1, args.repeats + 1):
        for t in counts:
            runs[t].append(run_one(spec_file(args, "TA2"), "digicgp", seed, None, sys.executable, t))
    print(HEADER)
    for t in counts:
        print(row(f"TA2 digicgp, {t} thread(s)", med(runs[t])), "  wall runs:",
              ", ".join(f"{r['wall_s']:.1f}" for r in runs[t]), flush=True)
    print(f"speed-up, 2 threads over 1 (wall, medians): "
          f"{med(runs[1])['wall_s'] / med(runs[2])['wall_s']:.2f}")


def scaling(args: argparse.Namespace) -> None:
    algo = args.algorithms[-1]
    print(f"time against pellet count (industrial geometry, 5.3 mm pellets, 16 voxels per dp, "
          f"{algo}, fill height varied)")
    print(HEADER)
    counts, times, walls, mems = [], [], [], []
    for fill in args.fills or []:
        r = run_one("data/beds/industrial.toml", algo, 1, {"column.fill_height_mm": fill},
                    threads=args.threads)
        counts.append(r["pellets"])
        times.append(r["cpu_s"])
        walls.append(r["wall_s"])
        mems.append(r["peak_mb"])
        print(row(f"fill {fill:g} mm", r), flush=True)
    b = slope(counts, times) if len(counts) > 1 else float("nan")
    if counts:
        print(f"scaling exponent: cpu time ~ pellets^{b:.2f}")
    print(f"\ntime against resolution (TA1, {algo})")
    print(HEADER)
    res, rtimes, rmems = [], [], []
    for vpd in args.vpds:
        r = run_one("data/beds/TA1.toml", algo, 1, {"lattice.voxels_per_dp": vpd},
                    threads=args.threads)
        res.append(vpd)
        rtimes.append(r["cpu_s"])
        rmems.append(r["peak_mb"])
        print(row(f"{vpd} voxels per dp", r), flush=True)
    c = slope(res, rtimes)
    print(f"scaling exponent: cpu time ~ (voxels per dp)^{c:.2f}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(2, 2, figsize=(10, 8))
        ax[0, 0].loglog(counts, times, "o-", label="CPU")
        ax[0, 0].loglog(counts, walls, "s--", label="wall")
        ax[0, 0].loglog(counts, [times[0] * (n / counts[0]) ** 1.1 for n in counts], ":",
                        color="grey", label="pellets^1.1")
        ax[0, 0].set(xlabel="pellets", ylabel="seconds",
                     title=f"industrial geometry, {algo}: time ~ pellets^{b:.2f}")
        ax[0, 0].legend()
        ax[0, 1].semilogx(counts, mems, "o-")
        ax[0, 1].set(xlabel="pellets", ylabel="peak RSS (MB)", title="peak memory")
        ax[1, 0].loglog(res, rtimes, "o-")
        ax[1, 0].set(xlabel="voxels per dp", ylabel="CPU seconds",
                     title=f"TA1, {algo}: time ~ (voxels per dp)^{c:.2f}")
        ax[1, 1].plot(res, rmems, "o-")
        ax[1, 1].set(xlabel="voxels per dp", ylabel="peak RSS (MB)", title="peak memory")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=100)
        print(f"plot: {args.plot}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs per case (median)")
    ap.add_argument("--algorithms", nargs="+", default=["digipac", "digicgp"])
    ap.add_argument("--beds", nargs="+", default=["TA1", "TA2"], help="paper beds to time")
    ap.add_argument("--threads", type=int, default=None, help="threads per bed (default: pack's)")
    ap.add_argument("--against", metavar="PYTHON", default=None,
                    help="the Python of another installation, timed side by side")
    ap.add_argument("--quick", action="store_true", help="paper beds only")
    ap.add_argument("--cli", action="store_true", help="time `bedscan simulate` (default options)")
    ap.add_argument("--threads-scaling", action="store_true", help="TA2 DigiCGP on 1 and 2 threads")
    ap.add_argument("--scaling", action="store_true",
                    help="growth of time and memory with pellets (industrial) and voxels per dp")
    ap.add_argument("--fills", type=float, nargs="*", default=[3.0, 6.0, 12.0, 25.0, 50.0, 115.0],
                    help="fill heights of the industrial bed (mm) for --scaling")
    ap.add_argument("--vpds", type=float, nargs="+", default=[8.0, 12.0, 16.0, 24.0, 32.0],
                    help="voxels per dp of TA1 for --scaling")
    ap.add_argument("--plot", default=None, help="PNG of the --scaling figures")
    ap.add_argument("--industrial", action="store_true",
                    help="the industrial bed once with a progress log (--log): time, memory, growth")
    ap.add_argument("--log", default=None, help="progress log of --industrial (JSON lines)")
    ap.add_argument("--growth", metavar="LOG", default=None,
                    help="only the growth figures (and --plot) of an --industrial progress log")
    ap.add_argument("--spec-dir", default=None,
                    help="folder of the paper beds' specs (default data/beds; an older engine "
                         "needs its own checkout's specs)")
    args = ap.parse_args(argv)
    if args.growth:
        growth(Path(args.growth), plot=args.plot)
        return 0

    print(load())
    warm = spec_file(args, "TA1")        # a spec both engines read
    run_one(warm, "digipac", 1, {"column.fill_height_mm": 30.0})   # warm-up
    if args.against:
        run_one(warm, "digipac", 1, {"column.fill_height_mm": 30.0}, args.against)
    chosen = False
    if args.cli:
        cli(args)
        chosen = True
    if args.threads_scaling:
        threads_scaling(args)
        chosen = True
    if args.scaling:
        scaling(args)
        chosen = True
    if args.industrial:
        industrial(args)
        chosen = True

    if args.quick or not chosen:
        paper_beds(args)
    if not (args.quick or chosen):
        args.plot = args.plot or None
        scaling(args)
    print(load())
    return 0


if __name__ == "__main__":
    sys.exit(main())
