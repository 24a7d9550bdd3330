"""Benchmark: digitising mesh particles (Raschig ring, trilobe) against the built-in cylinder.

Times, medians over random orientations:

* ``template build``: :func:`simulate._mesh_shapes.mesh_occupancy` of the
  shape's mesh at ``diameter / 80`` (once per shape);
* ``engine re-digitisation``: :func:`simulate.voxelise` at 12 and 16
  voxels per dp (the engine's own ``digitise_rows``: template lookups for
  mesh shapes, exact row intervals for the cylinder) -- this is the cost
  of every rotation the packing tests;
* ``direct mesh scan``: the ray-parity scan of the rotated mesh straight
  onto the lattice (the alternative to a template; not what the engine
  does, shown for the design choice);

and the voxel count of each against the analytic volume.

Usage: ``python benchmarks/bench_shapes.py [--orientations 200]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--orientations", type=int, default=200)
    args = ap.parse_args(argv)
    from bedscan._export import quaternion_matrices
    from simulate import Cylinder, voxelise
    from simulate import mesh_occupancy, raschig_ring, raschig_ring_mesh, trilobe, trilobe_mesh

    rng = np.random.default_rng(0)
    q = rng.normal(size=(args.orientations, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    rot = quaternion_matrices(q)
    cases = [
        ("raschig ring 10/5x10 mm", lambda: raschig_ring(10.0, 5.0, 10.0),
         lambda: raschig_ring_mesh(10.0, 5.0, 10.0), 10.0),
        ("trilobe 5.3 (2.9) x 10.6 mm", lambda: trilobe(5.3, 2.9, 10.6),
         lambda: trilobe_mesh(5.3, 2.9, 10.6), 5.3),
    ]
    mesh_occupancy(*(lambda m: (m.vertices, m.faces))(raschig_ring_mesh(4, 2, 4)), 0.5)  # compile
    voxelise(Cylinder(4.0, 4.0), (1, 0, 0, 0), 0.5)
    for name, make_shape, make_mesh, dp in cases:
        t0 = time.perf_counter()
        shape = make_shape()
        build = time.perf_counter() - t0
        mesh = make_mesh()
        print(f"{name}: {len(mesh.faces)} triangles, template {shape.occupancy.shape} cells of "
              f"{shape.spacing_mm:.4f} mm built in {build * 1e3:.1f} ms")
        for vpd in (12, 16):
            h = dp / vpd
            exact = shape.volume_mm3 / h ** 3
            ts, counts = [], []
            for k in range(len(q)):
                t0 = time.perf_counter()
                off = voxelise(shape, q[k], h, tuple(rng.random(3)))
                ts.append(time.perf_counter() - t0)
                counts.append(len(off) / exact - 1)
            td, cd = [], []
            for k in range(len(q)):
                v = mesh.vertices @ rot[k].T
                t0 = time.perf_counter()
                occ = mesh_occupancy(v, mesh.faces, h)
                td.append(time.perf_counter() - t0)
                cd.append(occ.sum() / exact - 1)
            cyl = Cylinder(dp, dp)
            tc = []
            for k in range(len(q)):
                t0 = time.perf_counter()
                voxelise(cyl, q[k], h)
                tc.append(time.perf_counter() - t0)
            print(f"  {vpd} voxels/dp: engine re-digitisation median "
                  f"{statistics.median(ts) * 1e6:7.0f} us (count error "
                  f"{min(counts) * 100:+.2f} .. {max(counts) * 100:+.2f} %); direct mesh scan "
                  f"{statistics.median(td) * 1e6:7.0f} us ({min(cd) * 100:+.2f} .. "
                  f"{max(cd) * 100:+.2f} %); cylinder {statistics.median(tc) * 1e6:5.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
