"""``bedscan scan SECTIONS --out BED.tif``: section photographs to a measured bed."""

from __future__ import annotations

import argparse

from compare import BedError, bulk_voidage, write_bed

from ._common import require_parent_folder, stage_progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scan", help="reconstruct a bed from serial-section photographs",
        description="Fit the column wall and tubes on every section, calibrate the pixel size "
                    "from the column diameter, register, correct the illumination, threshold "
                    "and write a measured bed TIFF (and optionally a QA folder).")
    p.add_argument("sections", metavar="SECTIONS",
                   help="folder of section images (PNG/JPEG/TIFF/BMP, numbered) or a multi-page TIFF")
    p.add_argument("--out", required=True, metavar="BED.tif", help="bed file to write")
    p.add_argument("--particle-mm", type=float, required=True, metavar="D",
                   help="pellet diameter dp (mm)")
    p.add_argument("--column-mm", type=float, default=80.0, help="column inner diameter (default 80)")
    p.add_argument("--slice-mm", type=float, default=1.0, help="section spacing (default 1)")
    p.add_argument("--tubes", type=int, default=0, metavar="N", help="internal tubes (default 0)")
    p.add_argument("--tube-mm", type=float, default=8.0, help="tube outer diameter (default 8)")
    p.add_argument("--threshold", type=float, default=None, metavar="T",
                   help="manual threshold on the illumination-corrected grey image (0..1); "
                        "default automatic per slice")
    p.add_argument("--solid", choices=("bright", "dark"), default="bright",
                   help="pellets are the bright (default) or the dark phase")
    p.add_argument("--qa", metavar="DIR", default=None,
                   help="write overlays, montage, slices.csv and qa.json here")
    p.add_argument("--qa-delta", type=float, default=0.05,
                   help="threshold sensitivity step, share of the phase contrast (default 0.05)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from bedscan import scan

    out = require_parent_folder(args.out, BedError)
    with stage_progress("scan", args.quiet) as progress:
        bed = scan(args.sections, particle_mm=args.particle_mm, column_mm=args.column_mm,
                   slice_mm=args.slice_mm, n_tubes=args.tubes, tube_mm=args.tube_mm,
                   threshold=args.threshold, solid=args.solid, qa_dir=args.qa,
                   qa_delta=args.qa_delta, progress=progress)
    write_bed(out, bed)
    prov = bed.provenance
    flagged = sum(1 for s in prov["slices"] if s["flags"])
    try:
        bulk = f"{bulk_voidage(bed).voidage:.4f}"
    except BedError:
        bulk = "n/a (too few slices for the end exclusions)"
    print(f"{out}: {bed.shape[0]} slices of {bed.shape[2]}x{bed.shape[1]} px, "
          f"{prov['pixel_mm']:.5f} mm/px, {len(bed.inserts_mm)} tube(s), bulk voidage {bulk}, "
          f"{flagged} flagged slice(s)" + (f"; QA in {args.qa}" if args.qa else ""))
    return 0
