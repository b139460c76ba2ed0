"""E4's shear viscosity, measured (scripts/paper/shear_wave.py): a shear wave
v_y = U sin(k x) in a periodic slab with no walls and no gravity decays as
exp(-nu k^2 t) (Navier-Stokes, an exact solution).  Monaghan's 2D estimate
for his term on every pair is nu = alpha c_s h / 8; E4 acts on approaching
pairs only, and the wave decays at about half of that.
mpisph.analysis.viscous_regime uses alpha c_s h / 16 as the artificial
viscosity's own, and this test holds it to 0.9-1.15 of that at h = 1.5 dx
(0.8-1.0 at 1.2 dx); the measured ratios, and alpha = 0.01, where the decay
is not exponential, are in docs/log/table1.md.  A few seconds."""
import numpy as np
import pytest

from conftest import script


@pytest.mark.parametrize("alpha, h_over_dx, t_end, lo, hi", [(0.05, 1.5, 3.0, 0.9, 1.15), (0.1, 1.2, 2.0, 0.8, 1.0)])
def test_shear_wave_decays_at_alpha_cs_h_over_16(alpha, h_over_dx, t_end, lo, hi):
    sw = script("shear_wave")
    sc, k, rec = sw.shear_wave(alpha, h_over_dx, t_end)
    nu, ratio, resid, left = sw.decay(sc, k, rec)
    assert resid < 0.03                # an exponential decay (alpha = 0.01: 0.07)
    assert left < 0.75                 # by a quarter at least
    assert lo <= ratio <= hi
    # E4 is antisymmetric in each pair: the total y momentum stays what it
    # was, to 1e-12 of the slab's mass times U
    py = rec[:, 2]
    assert np.max(np.abs(py - py[0])) <= 1e-12 * 1000.0 * sw.L * 1.0 * sw.U
