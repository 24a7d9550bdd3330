"""``bedscan simulate SPEC.toml --out BED.tif``: pack a bed with DigiPac or DigiCGP.

Repeats run in parallel processes (``--jobs``, :func:`simulate.executor`);
with one repeat the bed is ``pack(spec, rng=SEED)`` written to ``BED.tif``;
with ``N > 1`` repeat ``i`` is ``simulate.pack_repeat(spec, base_seed=SEED,
repeat=i)`` (seed ``simulate.repeat_seeds(SEED, N)[i]``: independent
streams, the seeds ``bedscan sweep`` uses) and is written to
``BED_r<i>.tif``. Each bed is summarised through :mod:`compare` (bulk
voidage).
Threads (``--threads``, default: the cores available, at most what the bed
can use) step pellets of one bed that are far apart at the same time; the
bed is the same, byte for byte, with any thread count. Repeats on several
processes share the cores: each process uses ``cores // jobs`` threads unless
``--threads`` says otherwise.
Before packing, the run is sized from the spec (:func:`simulate.estimate_pack`:
pellets, memory, a rough time), shown first in the progress display; a run
that needs more memory than the machine has is refused (exit 2) unless
``--no-memory-check``.
A run writes a checkpoint ``BED.tif.ckpt.npz`` every ``--checkpoint-every``
seconds; after a kill, the same command with ``--resume`` finishes to the
bed an uninterrupted run gives.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from compare import bulk_voidage, write_bed

from ._common import parse_set


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="pack a bed spec with DigiPac or DigiCGP",
        description="Pack the bed described by a TOML spec (see data/beds/) on a voxel lattice "
                    "and write it as a bed TIFF with labels and the particle table.")
    p.add_argument("spec", metavar="SPEC.toml", help="bed spec")
    p.add_argument("--out", required=True, metavar="BED.tif", help="output bed file")
    p.add_argument("--algorithm", choices=("digipac", "digicgp"), default=None,
                   help="packing algorithm (default: the spec's run.algorithm)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: the spec's run.seed)")
    p.add_argument("--repeats", type=int, default=1,
                   help="independent repeats written to BED_r<i>.tif (default 1)")
    p.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="threads within each bed (default: the cores available, divided "
                        "among --jobs processes, at most what the bed can use); the bed does "
                        "not depend on it")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the repeats on an existing Dask cluster (e.g. tcp://head:8786) "
                        "instead of local processes; workers need the spec and output paths")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a spec parameter by dotted name, e.g. "
                        "--set digicgp.rotation_cap_voxels=3 (repeatable)")
    p.add_argument("--checkpoint-every", type=float, default=None, metavar="S",
                   help="seconds between checkpoints (default: the spec's run.checkpoint_every_s)")
    p.add_argument("--resume", action="store_true",
                   help="continue from the checkpoint next to each output, if there is one")
    p.add_argument("--no-memory-check", action="store_true",
                   help="pack even when the estimated memory exceeds what the machine has")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(run=run)


def _outputs(out: Path, repeats: int) -> list[Path]:
    if repeats == 1:
        return [out]
    return [out.with_name(f"{out.stem}_r{i}{out.suffix}") for i in range(repeats)]


def _simulate_one(spec_path: str, overrides: list[tuple[str, Any]], algorithm: str | None,
                  seed: int, repeat: int | None, out: str, every: float | None, resume: bool, label: str,
                  quiet: bool, threads: int | None = None, memory_check: bool = False) -> dict[str, Any]:
    """Pack one bed and write it: ``pack(spec, rng=seed)``, or repeat ``repeat`` of base seed ``seed``."""
    from simulate import load_spec, pack, pack_repeat, repeat_seeds, spec_with

    spec = load_spec(spec_path)
    for name, value in overrides:
        spec = spec_with(spec, name, value)
    last = [0.0]

    def show(p: Any) -> None:
        now = time.monotonic()
        if quiet or now - last[0] < 1.0:
            return
        last[0] = now
        surface = "" if math.isnan(p.surface_mm) else f", surface {p.surface_mm:.1f}/{p.fill_height_mm:g} mm"
        print(f"{label}: batch {p.batch}, {p.poured} pellets poured, {p.settled} settled "
              f"({p.stage}){surface}, {p.attempts / 1e6:.2f} M attempts, {p.elapsed_s:.1f} s",
              file=sys.stderr, flush=True)

    t0 = time.monotonic()
    options = {"progress": show, "checkpoint": f"{out}.ckpt.npz", "checkpoint_every_s": every,
               "resume": resume, "threads": threads, "memory_check": memory_check}
    if repeat is None:
        bed = pack(spec, algorithm, seed, **options)
    else:
        bed = pack_repeat(spec, algorithm, seed, repeat, **options)
        seed = repeat_seeds(seed, repeat + 1)[repeat]
    write_bed(out, bed)
    bv = bulk_voidage(bed, empty="report")
    return {"out": out, "seed": seed, "pellets": len(bed.particles), "voidage": bv.voidage,
            "unavailable": bv.unavailable, "surface_mm": bv.surface_mm,
            "elapsed_s": time.monotonic() - t0,
            "algorithm": bed.source, "name": spec.name}


def _simulate_job(job: tuple[Any, ...]) -> dict[str, Any]:
    return _simulate_one(*job)


def run(args: argparse.Namespace) -> int:
    from simulate import (SpecError, check_memory, estimate_pack, executor, load_spec, repeat_seeds,
                          spec_with)

    if args.repeats < 1:
        raise SpecError(f"--repeats {args.repeats}: must be >= 1")
    if args.jobs < 1:
        raise SpecError(f"--jobs {args.jobs}: must be >= 1")
    if args.threads is not None and args.threads < 1:
        raise SpecError(f"--threads {args.threads}: must be >= 1")
    overrides = parse_set(args.set)
    spec = load_spec(args.spec)                      # validate before starting workers
    for name, value in overrides:
        spec = spec_with(spec, name, value)
    seed0 = spec.run.seed if args.seed is None else args.seed
    if seed0 < 0:
        raise SpecError(f"--seed {seed0}: must be >= 0")
    seeds = [seed0] if args.repeats == 1 else repeat_seeds(seed0, args.repeats)
    repeats = [None] if args.repeats == 1 else list(range(args.repeats))
    outs = _outputs(Path(args.out), args.repeats)
    if not outs[0].parent.is_dir():
        raise SpecError(f"{args.out}: output folder {outs[0].parent} does not exist")
    estimate = estimate_pack(spec, args.algorithm)   # from the spec alone, before allocating
    if not args.no_memory_check and args.scheduler is None:
        check_memory(spec, estimate, workers=min(args.jobs, args.repeats))
    if not args.quiet:
        each = " each" if args.repeats > 1 else ""
        print(f"{spec.name}: {estimate.summary()}{each}", file=sys.stderr, flush=True)
    # checked here for the local processes; workers on a cluster check their own machine
    remote_check = args.scheduler is not None and not args.no_memory_check
    jobs = [(str(args.spec), overrides, args.algorithm, seed0, i, str(o), args.checkpoint_every,
             args.resume, f"{spec.name} seed {seed}", args.quiet, args.threads, remote_check)
            for seed, i, o in zip(seeds, repeats, outs)]
    if args.scheduler is not None:       # the workers may run elsewhere: absolute paths
        jobs = [(str(Path(j[0]).resolve()), *j[1:5], str(Path(j[5]).resolve()), *j[6:]) for j in jobs]
    with executor(min(args.jobs, len(jobs)), args.scheduler) as ex:
        results = list(ex.map(_simulate_job, jobs))
    for r in results:
        bulk = (f"bulk voidage {r['voidage']:.4f}" if not r["unavailable"]
                else f"bulk voidage unavailable ({r['unavailable']})")
        print(f"wrote {r['out']}: {r['name']} {r['algorithm']} seed {r['seed']}, "
              f"{r['pellets']} pellets, {bulk} "
              f"(surface H = {r['surface_mm']:.1f} mm), {r['elapsed_s']:.1f} s")
    e = [r["voidage"] for r in results if not r["unavailable"]]
    if len(e) > 1:
        mean = sum(e) / len(e)
        sd = math.sqrt(sum((v - mean) ** 2 for v in e) / (len(e) - 1))
        print(f"bulk voidage over {len(e)} repeats: {mean:.4f} +- {sd:.4f} (sd)")
    return 0
