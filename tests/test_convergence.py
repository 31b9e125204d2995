#!/usr/bin/python3
"""tools/convergence.py on refinement series whose limit is known: f(h) = f0 + C h^p (+ D h^(p+1)).

    /usr/bin/python3 tests/test_convergence.py

Exit code 0 when every check passes, 1 when one fails. Pure Python: no h5py, no run.
"""

import math
import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import convergence  # noqa: E402


def sampled(f0, c, p, d=0.0, h=(0.4, 0.2, 0.1)):
    return [f0 + c * hi**p + d * hi ** (p + 1) for hi in h]


class ThreeMesh(unittest.TestCase):
    def test_exact_power_law_is_recovered(self):
        # f = 3 + 0.5 h^2 on h = 0.4, 0.2, 0.1: the order 2 and the limit 3 exactly (round-off:
        # the differences of O(0.01) values carry ~1e-16 / 1e-2 relative error).
        result = convergence.three_mesh(*sampled(3.0, 0.5, 2.0))
        self.assertAlmostEqual(result["order"], 2.0, delta=1e-12)
        self.assertAlmostEqual(result["extrapolated"], 3.0, delta=1e-13)
        # GCI_fine = Fs |f1 - f2| / (|f1| (2^p - 1)): f1 - f2 = -0.5 (0.01 - 0.04) ... by hand:
        fine, medium = 3.0 + 0.5 * 0.01, 3.0 + 0.5 * 0.04
        self.assertAlmostEqual(result["gci_fine"], 1.25 * abs(fine - medium) / fine / 3.0, delta=1e-15)
        # On an exact power law the asymptotic ratio GCI_32 / (2^p GCI_21) is f1 / f2 (the two GCIs
        # are relative to different values): within 1.5 % here.
        self.assertAlmostEqual(result["asymptotic_ratio"], fine / medium, delta=1e-12)
        # The band covers the true error with the safety factor to spare: 1.25x the error exactly.
        self.assertAlmostEqual(result["band"], 1.25 * abs(fine - 3.0), delta=1e-15)
        self.assertAlmostEqual(result["fine_to_extrapolated"], abs(fine / 3.0 - 1.0), delta=1e-15)

    def test_first_order_with_a_higher_term_is_covered(self):
        # f = 1 - 0.3 h + 0.2 h^2: the h^2 term opposes the h term, so the observed order on these
        # meshes is log2(0.036 / 0.024) = 0.585, not 1; the band, built on it, still covers the
        # fine mesh's true error 0.028 (0.06) and the estimate is nearer the limit than the mesh.
        values = sampled(1.0, -0.3, 1.0, d=0.2)
        result = convergence.three_mesh(*values)
        self.assertAlmostEqual(result["order"], math.log2(0.036 / 0.024), delta=1e-12)
        self.assertGreater(result["band"], abs(values[-1] - 1.0))
        self.assertLess(abs(result["extrapolated"] - 1.0), abs(values[-1] - 1.0))

    def test_oscillating_series_has_no_order_and_the_fallback_band(self):
        result = convergence.three_mesh(2.0, 2.1, 2.05)
        self.assertIsNone(result["order"])
        self.assertIsNone(result["extrapolated"])
        self.assertFalse(result["asymptotic"])
        self.assertAlmostEqual(result["band"], 3.0 * 0.05, delta=1e-12)

    def test_order_outside_the_range_is_not_asymptotic(self):
        # Differences 0.1 then 0.09: p = 0.15 < 0.5.
        result = convergence.three_mesh(1.0, 1.1, 1.19)
        self.assertIsNone(result["order"])
        self.assertAlmostEqual(result["band"], 3.0 * 0.09, delta=1e-12)

    def test_crossing_near_the_finest_mesh_keeps_the_coarse_difference(self):
        # 1.0, 1.5, 1.5001: p = 12 is no order of these schemes (two curves crossing); the band is
        # 3 x the coarse difference over r = 3 x 0.25, not 3 x the last 0.0001.
        result = convergence.three_mesh(1.0, 1.5, 1.5001)
        self.assertIsNone(result["order"])
        self.assertAlmostEqual(result["band"], 3.0 * 0.25, delta=1e-12)
        # p = 4 (differences 0.16, 0.01) is above the range too: 3 x 0.08.
        self.assertIsNone(convergence.three_mesh(1.0, 1.16, 1.17)["order"])
        self.assertAlmostEqual(convergence.three_mesh(1.0, 1.16, 1.17)["band"], 3.0 * 0.08, delta=1e-12)

    def test_converged_and_missing_values(self):
        self.assertEqual(convergence.three_mesh(1.0, 1.0, 1.0)["band"], 0.0)
        self.assertIsNone(convergence.three_mesh(1.0, float("nan"), 1.0)["band"])
        two = convergence.series([1.0, 1.02])
        self.assertIsNone(two["order"])
        self.assertAlmostEqual(two["band"], 0.06, delta=1e-12)
        # series() takes the last three of a longer list.
        values = [9.0] + sampled(3.0, 0.5, 2.0)
        self.assertAlmostEqual(convergence.series(values)["extrapolated"], 3.0, delta=1e-13)


if __name__ == "__main__":
    unittest.main()
