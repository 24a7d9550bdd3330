"""Where a plain tube's excess voidage sits: bulk, first wall layer and near-wall profile.

Packs plain tubes (``data/beds/plain_spheres.toml`` or ``plain_cylinders.toml``,
poured, frictionless) at the given column/pellet ratios D/d, resolutions
(voxels per dp), algorithms and settings, ``--seeds`` repeats each (seeds
``simulate.repeat_seeds(run.seed, n)``), one thread, and prints per case:

- the bulk voidage (``compare.bulk_voidage``, the bed measured whole, 1 dp
  excluded at both ends), mean and sd, beside Dixon (1988) and Benyahia &
  O'Neill (2005);
- the first wall layer: pellets more than 1.5 dp from the floor and the
  surface whose centre lies within 0.55 dp of the wall, per dp^2 of wall
  (at the radius of their centres), and the share of those more than
  0.05 dp off the wall (centre beyond 0.55 dp) among the pellets within
  0.75 dp;
- the radial voidage in rings 0.05 dp wide from the wall (spheres: de
  Klerk's (2003) near-wall branch, ``z <= 0.637 dp``, needs no bulk value
  and is printed beside it), and its mean over 0-0.5 dp.

Usage (the figures of the README's "Known limits"; ``nice -n 19``)::

    python benchmarks/wall_zone.py --shape sphere --ratios 5 --vpds 12 16 24 32 --seeds 6
    python benchmarks/wall_zone.py --shape sphere --ratios 5 --algorithms digipac digicgp --seeds 4
    python benchmarks/wall_zone.py --shape sphere --ratios 5 --set settle.k_per_voxels_per_dp=8

``--set NAME=VALUE`` (repeatable) changes one spec field for every case.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from compare import (benyahia_oneill_2005_cylinders, benyahia_oneill_2005_spheres, bulk_voidage,
                     de_klerk_2003_spheres, dixon_1988_cylinders, dixon_1988_spheres,
                     equivalent_volume_diameter, radial_voidage)
from simulate import load_spec, pack, repeat_seeds, spec_with

ROOT = Path(__file__).resolve().parents[1]
RING_DP = 0.05


def correlations(shape: str, ratio: float, d_mm: float, length_mm: float | None) -> tuple[float, float]:
    if shape == "sphere":
        return float(dixon_1988_spheres(ratio)), float(benyahia_oneill_2005_spheres(ratio))
    x = ratio * d_mm / float(equivalent_volume_diameter(d_mm, length_mm))
    return float(dixon_1988_cylinders(x)), float(benyahia_oneill_2005_cylinders(x))


def first_layer(bed, d_mm: float) -> tuple[float, float]:
    """Pellets within 0.55 dp of the wall per dp^2 of wall, and the share
    of those within 0.75 dp whose centre lies beyond 0.55 dp."""
    t = bed.particles
    top = float(t.z_mm.max())
    sel = (t.z_mm > 1.5 * d_mm) & (t.z_mm < top - 1.5 * d_mm)
    r = np.hypot(t.y_mm[sel] - bed.axis_yx_mm[0], t.x_mm[sel] - bed.axis_yx_mm[1])
    gap = (bed.radius_mm - r.to_numpy()) / d_mm          # centre distance from the wall, dp
    height_dp = (top - 3.0 * d_mm) / d_mm
    wall_dp2 = 2.0 * np.pi * (bed.radius_mm / d_mm - 0.5) * height_dp
    touching = int((gap < 0.55).sum())
    near = gap < 0.75
    off = float(((gap >= 0.55) & near).sum() / max(int(near.sum()), 1))
    return touching / wall_dp2, off


def run_case(shape: str, ratio: float, vpd: float, algorithm: str, seeds: int,
             settings: list[tuple[str, object]]) -> dict:
    spec = load_spec(ROOT / "data" / "beds" / f"plain_{'spheres' if shape == 'sphere' else 'cylinders'}.toml")
    d = spec.particle.diameter_mm
    spec = spec_with(spec_with(spec, "column.diameter_mm", ratio * d), "lattice.voxels_per_dp", float(vpd))
    for name, value in settings:
        spec = spec_with(spec, name, value)
    n_rings = max(1, int(round(0.5 * ratio / RING_DP)))
    bulks, layers, offs, profiles = [], [], [], []
    t0 = time.perf_counter()
    for seed in repeat_seeds(spec.run.seed, seeds):
        bed = pack(spec, algorithm, rng=int(seed), threads=1)
        bulks.append(bulk_voidage(bed).voidage)
        density, off = first_layer(bed, d)
        layers.append(density)
        offs.append(off)
        profiles.append(np.asarray(radial_voidage(bed, n_rings).voidage)[::-1])   # from the wall in
    profile = np.mean(profiles, axis=0)
    z = (np.arange(n_rings) + 0.5) * RING_DP
    dixon, bo = correlations(shape, ratio, d, spec.particle.length_mm)
    out = {"shape": shape, "D/d": ratio, "voxels_per_dp": vpd, "algorithm": algorithm,
           "settings": {k: v for k, v in settings}, "n": seeds,
           "bulk_mean": float(np.mean(bulks)), "bulk_sd": float(np.std(bulks, ddof=1)) if seeds > 1 else 0.0,
           "dixon": dixon, "benyahia_oneill": bo,
           "first_layer_per_dp2": float(np.mean(layers)), "first_layer_off_wall": float(np.mean(offs)),
           "wall_distance_dp": z.tolist(), "radial_from_wall": profile.tolist(),
           "mean_0_0.5dp": float(profile[z < 0.5].mean()), "cpu_s": time.perf_counter() - t0}
    if shape == "sphere":
        near = z <= 0.637
        out["de_klerk_near_wall"] = de_klerk_2003_spheres(z[near], 0.4).tolist()   # eb-free branch
        out["de_klerk_mean_0_0.5dp"] = float(np.mean(de_klerk_2003_spheres(z[z < 0.5], 0.4)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shape", choices=("sphere", "cylinder"), default="sphere")
    ap.add_argument("--ratios", nargs="+", type=float, default=[5.0])
    ap.add_argument("--vpds", nargs="+", type=float, default=[16.0])
    ap.add_argument("--algorithms", nargs="+", default=["digicgp"])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--out", default=None, help="JSON file of the results")
    args = ap.parse_args(argv)
    settings = []
    for item in args.set:
        name, _, text = item.partition("=")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        settings.append((name, value))
    results = []
    for ratio in args.ratios:
        for vpd in args.vpds:
            for algorithm in args.algorithms:
                r = run_case(args.shape, ratio, vpd, algorithm, args.seeds, settings)
                results.append(r)
                print(f"{args.shape} D/d {ratio:g} {vpd:g} vox/dp {algorithm} {args.set or ''}: bulk "
                      f"{r['bulk_mean']:.4f} +- {r['bulk_sd']:.4f} (n {r['n']}; Dixon {r['dixon']:.3f}, "
                      f"B&O {r['benyahia_oneill']:.3f}); first layer {r['first_layer_per_dp2']:.3f} per dp^2, "
                      f"{100 * r['first_layer_off_wall']:.0f} % off the wall; 0-0.5 dp "
                      f"{r['mean_0_0.5dp']:.3f}" + (f" (de Klerk {r['de_klerk_mean_0_0.5dp']:.3f})"
                                                    if "de_klerk_mean_0_0.5dp" in r else "")
                      + f"; {r['cpu_s']:.0f} s", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
