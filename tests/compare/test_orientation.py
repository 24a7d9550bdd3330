"""compare.orientation: pellet-axis statistics of hand-placed pellets with known axes."""

import math

import numpy as np
import pandas as pd
import pytest

from compare import Bed, orientation


def test_orientation_of_known_axes():
    # column R = 10 mm at (10, 10); dp = 1 mm; pellets at z = 5 mm
    t = pd.DataFrame({
        "id": [1, 2, 3, 4], "z_mm": [5.0, 5.0, 5.0, 50.0], "y_mm": [10.0, 10.0, 10.0, 10.0],
        "x_mm": [19.5, 19.5, 12.0, 19.5], "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
        # 1: tangential (along y) at the wall; 2: radial (along x) at the wall; 3: bulk, tilted 60 deg
        "axis_z": [0.0, 0.0, 0.5, 1.0], "axis_y": [1.0, 0.0, 0.0, 0.0],
        "axis_x": [0.0, 1.0, math.sqrt(0.75), 0.0]})
    bed = Bed(np.zeros((60, 20, 20), np.uint8), spacing_mm=(1, 1, 1), axis_yx_mm=(10, 10), radius_mm=10,
              particle_diameter_mm=1, particles=t)
    o = orientation([bed], [(0.0, 10.0)])  # pellet 4 lies above the range
    assert (o.n_near_wall, o.n_bulk) == (2, 1)
    assert o.fraction_parallel_to_wall == 0.5
    assert o.mean_cos_wall_near_wall == pytest.approx(0.5)
    assert o.mean_cos_z_bulk == pytest.approx(0.5)
    np.testing.assert_allclose(o.hist_cos_wall_near_wall[[0, -1]], [0.5, 0.5])
    assert o.hist_cos_z_bulk[5] == 1.0 and o.fraction_vertical_bulk == 0.0
