"""Unit tests of scripts/granflow_sweep/theory.py (python3 -m unittest).

References: REFERENCES.md sec. 4 (dilute 2D Grad: N1 = 0.727, 0.490 at e = 0.5,
0.7) and sec. 5 (f_mu / f_mu(elastic) = 0.725, 0.888 at e = 0.7, 0.9; the
appendix's T*(0.5, 0.7) = 1.008); and an independent numerical solution: the
Grad moment equations for P_xx, P_yy, P_xy integrated in time to their steady
state, which must give the closed forms' T* and N1.
"""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from granflow_sweep import theory  # noqa: E402


def grad_steady_state(nu, e, steps=400000):
    """Integrate the dilute Grad moment equations of uniform shear flow (m = sigma = 1,
    gamma = 1, n = 4 nu / pi) from an isotropic start to the steady state:
        dP_xx/dt = -2 P_xy - nu0 [beta (P_xx - p) + zeta* p]
        dP_yy/dt =         - nu0 [beta (P_yy - p) + zeta* p]
        dP_xy/dt = -P_yy   - nu0 beta P_xy
    with p = (P_xx + P_yy)/2 = n T and nu0 = p / eta0, eta0 = sqrt(T/pi)/2.
    Returns (T*, N1)."""
    n = 4.0 * nu / math.pi
    z, b = theory.zeta_star(e), theory.beta(e)
    # start near the answer's scale (the transient is then a few 1/nu0)
    pxx = pyy = n * 0.5 * theory.tstar_grad_dilute(nu, e)
    pxy = 0.0
    p = pxx
    for _ in range(steps):
        p = 0.5 * (pxx + pyy)
        t = p / n
        nu0 = p / (0.5 * math.sqrt(t / math.pi))
        dt = 0.02 / nu0
        dxx = -2.0 * pxy - nu0 * (b * (pxx - p) + z * p)
        dyy = -nu0 * (b * (pyy - p) + z * p)
        dxy = -pyy - nu0 * b * pxy
        pxx += dt * dxx
        pyy += dt * dyy
        pxy += dt * dxy
    p = 0.5 * (pxx + pyy)
    return p / n, (pxx - pyy) / p


class GradTheory(unittest.TestCase):
    def test_references_sec4(self):
        self.assertAlmostEqual(theory.n1_grad(0.5), 0.727, places=3)
        self.assertAlmostEqual(theory.n1_grad(0.7), 0.490, places=3)
        for e in (0.3, 0.5, 0.7, 0.9, 0.99):
            xx, yy = theory.pressure_ratios(e)
            self.assertAlmostEqual(xx + yy, 2.0, places=14)
            self.assertAlmostEqual(xx - yy, theory.n1_grad(e), places=14)

    def test_references_sec5(self):
        self.assertAlmostEqual(theory.fmu_ratio(0.7), 0.725, places=3)
        self.assertAlmostEqual(theory.fmu_ratio(0.9), 0.888, places=3)
        self.assertAlmostEqual(theory.fmu_ratio(1.0), 1.0, places=14)
        self.assertAlmostEqual(theory.tstar_elastic_enskog(0.5, 0.7), 1.008, places=3)
        self.assertAlmostEqual(theory.fmu_elastic(1e-9) * theory.g_henderson(1e-9),
                               math.sqrt(math.pi) / 8, places=6)

    def test_elastic_limits(self):
        self.assertEqual(theory.n1_grad(1.0), 0.0)
        self.assertEqual(theory.tstar_grad_dilute(0.05, 1.0), math.inf)
        # as e -> 1 the dilute Grad T* meets the appendix's dilute limit pi / (32 (1 - e^2) nu^2)
        for e in (0.999, 0.9999):
            want = math.pi / (32 * (1 - e * e) * 0.05 ** 2)
            self.assertLess(abs(theory.tstar_grad_dilute(0.05, e) / want - 1), 3 * (1 - e))
        # and the Enskog-factored Grad T* tends to the dilute one as nu -> 0
        for e in (0.5, 0.9):
            r = theory.tstar_inelastic_enskog(1e-6, e) / theory.tstar_grad_dilute(1e-6, e)
            self.assertAlmostEqual(r, 1.0, places=5)

    def test_moment_equations(self):
        """The closed forms against a time integration of the moment equations."""
        for e in (0.5, 0.7, 0.9):
            t, n1 = grad_steady_state(0.05, e, steps=20000)
            self.assertAlmostEqual(t / theory.tstar_grad_dilute(0.05, e), 1.0, places=6)
            self.assertAlmostEqual(n1, theory.n1_grad(e), places=8)
            # gamma / nu0 from the steady state
            nu0 = 2 * (4 * 0.05 / math.pi) * math.sqrt(math.pi * t)
            self.assertAlmostEqual(1 / nu0, theory.shear_rate_reduced(e), places=6)


if __name__ == "__main__":
    unittest.main()
