"""Packing a bed loads only what packing needs: no bedscan, OpenCV, scikit-image or SciPy modules.

numba itself imports parts of SciPy when SciPy is installed (a version
check at import, its BLAS bindings when it first compiles or loads a
kernel); those modules are measured in a fresh process that runs one
trivial numba function, and packing may load no SciPy module beyond them.
"""

import json
import subprocess
import sys

HEAVY = ("bedscan", "cv2", "skimage", "PIL", "matplotlib")

_PACK = """
import json, sys
import simulate
spec = simulate.spec_from_dict({"column": {"diameter_mm": 12, "fill_height_mm": 4},
                                "particle": {"shape": "sphere", "diameter_mm": 3},
                                "lattice": {"voxels_per_dp": 6}})
bed = simulate.pack(spec, "digipac", rng=1)
assert bed.particles is not None and len(bed.particles) > 0
print(json.dumps(sorted(sys.modules)))
"""


def _modules(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         timeout=300).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_pack_in_a_fresh_process_loads_no_imaging_or_scipy_module():
    loaded = _modules(_PACK)
    assert "simulate" in loaded and "compare" in loaded
    heavy = sorted(m for m in loaded if m.split(".")[0] in HEAVY)
    assert heavy == []
    baseline = _modules("import json, sys, numba\n"
                        "f = numba.njit(lambda x: x + 1)\n"
                        "assert f(1) == 2\n"
                        "print(json.dumps(sorted(sys.modules)))")
    scipy_extra = sorted(m for m in loaded - baseline if m.split(".")[0] == "scipy")
    assert scipy_extra == []
