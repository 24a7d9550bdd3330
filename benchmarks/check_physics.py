"""Did the physics change? Bulk and radial voidage of TA1 and TA2 against a stored run.

For a change of the engine that changes the random stream (so that beds
differ bit for bit from before): pack TA1 and TA2, both algorithms, with
the validation's repeats and seeds (``run_ensemble``, base seed
``run.seed``), and compare with the stored validation run
(``docs/validation/table1.csv`` and ``radial.csv``, made by the engine
before the change): the bulk voidage means should agree within two
standard errors of their difference, and the radial profiles ring by ring
within two standard errors (about 95 % of the rings, by chance alone).

Usage::

    python benchmarks/check_physics.py --jobs 2 --out physics.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from simulate import load_spec, run_ensemble

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beds", nargs="+", default=["TA1", "TA2"])
    ap.add_argument("--algorithms", nargs="+", default=["digipac", "digicgp"])
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--reference", default=str(ROOT / "docs" / "validation"))
    ap.add_argument("--out", default=None, help="JSON file of the results")
    args = ap.parse_args(argv)
    ref = Path(args.reference)
    table = pd.read_csv(ref / "table1.csv").set_index("bed")
    radial = pd.read_csv(ref / "radial.csv")
    results = []
    ok_all = True
    for bed in args.beds:
        spec = load_spec(ROOT / "data" / "beds" / f"{bed}.toml")
        for algo in args.algorithms:
            t0 = time.perf_counter()
            ens = run_ensemble(spec, repeats=args.repeats, algorithm=algo, jobs=args.jobs)
            wall = time.perf_counter() - t0
            row = ens.summary.iloc[0]
            mean, sd, n = float(row["bulk_voidage_mean"]), float(row["bulk_voidage_sd"]), int(row["n"])
            rmean = float(table.loc[bed, f"ours_{algo}_mean"])
            rsd = float(table.loc[bed, f"ours_{algo}_sd"])
            rn = int(table.loc[bed, f"ours_{algo}_n"])
            se = math.sqrt(sd ** 2 / n + rsd ** 2 / rn)
            bulk_ok = abs(mean - rmean) <= 2 * se
            new_r = ens.radial.sort_values("ring")
            old_r = radial[radial["bed"] == bed].sort_values("ring")
            m_new, s_new = new_r["voidage_mean"].to_numpy(), new_r["voidage_sd"].to_numpy()
            m_old, s_old = old_r[f"{algo}_mean"].to_numpy(), old_r[f"{algo}_sd"].to_numpy()
            ring_se = np.sqrt(s_new ** 2 / n + s_old ** 2 / rn)
            inside = np.abs(m_new - m_old) <= 2 * ring_se
            in_band = np.abs(m_new - m_old) <= s_old      # the reference's +-1 sd band
            res = {"bed": bed, "algorithm": algo, "n": n, "bulk_mean": mean, "bulk_sd": sd,
                   "reference_mean": rmean, "reference_sd": rsd, "reference_n": rn,
                   "difference": mean - rmean, "two_se": 2 * se, "bulk_within_2se": bool(bulk_ok),
                   "rings_within_2se": int(inside.sum()), "rings": int(len(inside)),
                   "rings_within_reference_sd_band": int(in_band.sum()),
                   "wall_distance_dp": new_r["wall_distance_dp"].round(4).tolist(),
                   "radial_mean": m_new.round(5).tolist(), "radial_sd": s_new.round(5).tolist(),
                   "reference_radial_mean": m_old.round(5).tolist(),
                   "reference_radial_sd": s_old.round(5).tolist(),
                   "radial_max_abs_difference": float(np.max(np.abs(m_new - m_old))),
                   "radial_rms_difference": float(np.sqrt(np.mean((m_new - m_old) ** 2))),
                   "pellets_mean": float(row["pellets_mean"]), "wall_s": wall,
                   "seeds": [r.seed for r in ens.repeats],
                   "bulk_each": [r.bulk_voidage for r in ens.repeats]}
            ok_all &= bulk_ok
            results.append(res)
            print(f"{bed} {algo}: bulk {mean:.4f} +- {sd:.4f} (n={n}) against {rmean:.4f} +- "
                  f"{rsd:.4f} (n={rn}): difference {mean - rmean:+.4f}, 2 SE {2 * se:.4f} "
                  f"{'within' if bulk_ok else 'OUTSIDE'}; rings within 2 SE "
                  f"{int(inside.sum())}/{len(inside)}, within the reference's sd band "
                  f"{int(in_band.sum())}/{len(inside)}, radial RMS difference "
                  f"{res['radial_rms_difference']:.4f}; {wall:.0f} s", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1))
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main())
