"""scripts/paper/alpha_law.py's reach analysis on a made-up reach whose answers are
known: layer means, the E19 slope a and the velocity spread u'."""
import numpy as np

from conftest import script

alpha_law = script("alpha_law")


def test_reach_layers_recover_the_log_law_and_the_spread():
    dx, depth, ks, a, b, sigma = 0.1, 1.0, 0.01, 0.4, 2.0, 0.05
    rng = np.random.default_rng(7)
    # 400 columns, particles at the centres of layers of one dx, a log-law vx
    # with a symmetric +-sigma disturbance (exact spread sigma in every layer)
    z_rows = (np.arange(10) + 0.5) * dx
    y = np.repeat(z_rows, 400)
    sign = np.concatenate([rng.permutation(np.r_[np.ones(200), -np.ones(200)]) for _ in z_rows])
    vx = a * np.log(y / ks) + b + sigma * sign
    z, u, sd = alpha_law.reach_layers(y, vx, dx, depth)
    kept = z_rows[z_rows < 0.9 * depth]
    np.testing.assert_allclose(z, kept, rtol=1e-12)
    np.testing.assert_allclose(sd, sigma, rtol=1e-9)
    fit_a, fit_b, rms = alpha_law.fit_log_law(z, u, ks)
    np.testing.assert_allclose([fit_a, fit_b], [a, b], rtol=1e-9)
    assert rms < 1e-9
