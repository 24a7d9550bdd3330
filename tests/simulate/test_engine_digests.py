"""The engine's beds, byte for byte, against digests recorded before its
speed work (commit 3381d82): a faster kernel must draw the same random
numbers and make the same voxels, or the calibration and the physics checks
made with the earlier engine no longer hold.

If one of these fails on purpose (a change of the random stream or of the
digitisation), re-run ``benchmarks/check_physics.py`` and record the new
digests with the reason.
"""

import hashlib

import numpy as np
import pytest

from simulate import pack, spec_from_dict

BASE = {"column": {"diameter_mm": 36.0, "fill_height_mm": 10.0},
        "tubes": [{"radial_mm": 8.0, "angle_deg": 40.0, "diameter_mm": 6.0}],
        "particle": {"shape": "cylinder", "diameter_mm": 5.0, "length_mm": 5.0},
        "lattice": {"voxels_per_dp": 14}, "pour": {"batch_size": 25}}
CASES = {
    "cylinder digipac": (BASE, "digipac"),
    "cylinder digicgp": (BASE, "digicgp"),
    "long cylinder digicgp": ({**BASE, "particle": {"shape": "cylinder", "diameter_mm": 4.0,
                                                    "length_mm": 7.0}}, "digicgp"),
    "sphere digicgp": ({**BASE, "particle": {"shape": "sphere", "diameter_mm": 5.0}}, "digicgp"),
    "friction tapped digicgp": ({**BASE, "friction": {"mu": 0.4},
                                 "pour": {"batch_size": 25, "protocol": "handful-tapped"}}, "digicgp"),
    "tapped digipac": ({**BASE, "pour": {"batch_size": 25, "protocol": "handful-tapped"}}, "digipac"),
}

DIGESTS = {
    "cylinder digipac": "867988890aa33e441ad2732b6f4f2bd6b8be5b55459b8637e85b12ef9661c6d5",
    "cylinder digicgp": "d36cb7f1e05044a924939caedd0b0ce72fea571e2a4ca1ce33fa873beba5e0f1",
    "long cylinder digicgp": "48eaddaa7f4441bf5ad80e7c21ec620f289f5699330435cddaa2d804f3f4cf80",
    "sphere digicgp": "6c96bddb5b04967f48957cc2891cb7544505759b4e34511dfeba425d796db7dc",
    "friction tapped digicgp": "6b614ac1b565656731b58026a7f119f04bf8f21b797f336d2b9a92381562f43a",
    "tapped digipac": "38d84502f2fbb9ab5c09430ad652f72e341726521487ef70ffdc33521c024ffa"
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bed_bytes_unchanged(name):
    """Labels and particle table of a small bed (seed 3, one thread) hash to
    the recorded digest: cylinders and spheres, both algorithms, friction and
    tapping."""
    d, algo = CASES[name]
    bed = pack(spec_from_dict(d, "digest.toml"), algorithm=algo, rng=3, threads=1)
    h = hashlib.sha256(np.ascontiguousarray(bed.labels).tobytes())
    h.update(bed.particles.to_csv(index=False).encode())
    assert h.hexdigest() == DIGESTS[name]
