"""Uniform-flow relations and the calibration of the friction wall (docs/method.md sections 6-7).

Plain functions of floats (numpy arrays work too), SI units, 2D channels of
unit width with no side-wall friction, so the hydraulic radius R_h is the
depth H.  Each function cites the paper's equation.

The design chain a user follows (``mpisph design``):

    q, n, S0  --E8-->  normal depth H and velocity V
    H, alpha  --E30--> dx (D_a = kappa / C_alpha), or dx --E30--> alpha
    n, H      --E12--> k_s;  H, S0 --E10--> v*;  E28 --> a;  E23 --> b
    everything --E31--> C_rough (with C_e of E25, 1.74 by default)

E31 is the paper's relation, for the paper's model.  ``design`` gives the
C_rough of mpisph's calibrated model from its own force balance
(``c_rough_balance``, measured on its reaches), E31's beside it.
"""
import math

import numpy as np

G = 9.81            # m/s^2
KAPPA = 0.4         # von Karman constant (E9)
C_E = 1.74          # E25: mean effective-distance coefficient over the calibration runs
LOG_LAW_B = 8.5     # E9 additive constant for a rough wall


# ----------------------------------------------------------------- uniform flow (E7-E13)
def manning_n(depth, velocity, slope):
    """E8 with R_h = H: n = H^(2/3) S0^(1/2) / V."""
    return depth ** (2.0 / 3.0) * np.sqrt(slope) / velocity


def normal_depth(q, n, slope):
    """E8 solved for H at unit discharge q = H V: H = (q n / S0^(1/2))^(3/5)."""
    return (q * n / np.sqrt(slope)) ** 0.6


def normal_velocity(q, n, slope):
    return q / normal_depth(q, n, slope)


def friction_slope(depth, velocity, n):
    """E8: S_f = n^2 V^2 / R_h^(4/3)."""
    return n * n * velocity * velocity / depth ** (4.0 / 3.0)


def shear_velocity(depth, slope, g=G):
    """E10: in uniform flow tau_b = rho v*^2 = rho g R_h S0, so v* = sqrt(g H S0)."""
    return np.sqrt(g * depth * slope)


def bed_stress(depth, slope, rho=1000.0, g=G):
    """E7: tau_b = rho g R_h S0 (Pa) in uniform flow."""
    return rho * g * depth * slope


def ks_from_n(n, depth, g=G):
    """E12: k_s = 11 R_h exp(-kappa R_h^(1/6) / (n sqrt(g)))."""
    return 11.0 * depth * np.exp(-KAPPA * depth ** (1.0 / 6.0) / (n * np.sqrt(g)))


def n_from_ks(ks, depth, g=G):
    """E12 inverted: n = kappa R_h^(1/6) / (sqrt(g) ln(11 R_h / k_s))."""
    return KAPPA * depth ** (1.0 / 6.0) / (np.sqrt(g) * np.log(11.0 * depth / ks))


def mean_velocity_log_law(ks, depth, slope, g=G):
    """E11: V = (v*/kappa) ln(11 R_h / k_s)."""
    return shear_velocity(depth, slope, g) / KAPPA * np.log(11.0 * depth / ks)


def discretisation_number(dx, depth):
    """E13: D_a = dx / H."""
    return dx / depth


# ----------------------------------------------------------------- what SPH gives (E19-E30)
def c_alpha(alpha):
    """E29: C_alpha = 550 alpha + 2.5."""
    return 550.0 * alpha + 2.5


def similarity_number(alpha, d_a):
    """E30: C_alpha D_a / kappa; 1 is the target (above: too turbulent, below: too smooth)."""
    return c_alpha(alpha) * d_a / KAPPA


def dx_for_similarity(depth, alpha):
    """E30 solved for the particle size: D_a = kappa / C_alpha, dx = D_a H."""
    return KAPPA / c_alpha(alpha) * depth


def alpha_for_similarity(d_a):
    """E30 solved for alpha at a given D_a: C_alpha = kappa / D_a.  Negative
    means no alpha >= 0 reaches 1 at this D_a (the particles are too coarse)."""
    return (KAPPA / d_a - 2.5) / 550.0


def log_law_a(u_star, alpha, d_a):
    """E28: a = v* / (C_alpha D_a) (E26 at alpha = 0.01: a = v* / (8 D_a))."""
    return u_star / (c_alpha(alpha) * d_a)


def log_law_b(velocity, a, depth, ks):
    """E23: b = V - a (ln(R_h / k_s) - 1), from the depth mean of E19."""
    return velocity - a * (np.log(depth / ks) - 1.0)


def log_profile(z, a, b, ks):
    """E19: v(z) = a ln(z / k_s) + b."""
    return a * np.log(z / ks) + b


def eddy_viscosity(z, depth, slope, a, g=G):
    """E22: nu_t(z) = (g S0 / a) (H - z) z (parabolic), from E20 and E21."""
    return g * slope / a * (depth - z) * z


def effective_distance(c_rough, depth, slope, a, b, ks, g=G):
    """E24 solved for d_e: g (H - d_e) S0 = C_rough (a ln(d_e / k_s) + b)^2.

    The left side falls and the right side rises with d_e (for a > 0, where
    the point velocity is positive), so the root in (k_s, H) is unique;
    found by bisection.  Returns NaN when there is no root in that range.
    """
    def gap(d):
        return g * (depth - d) * slope - c_rough * (a * math.log(d / ks) + b) ** 2
    lo, hi = ks * (1 + 1e-12), depth
    # the velocity may be negative very near k_s (b < 0): start where it is positive
    if a > 0 and b < 0:
        lo = max(lo, ks * math.exp(-b / a))
    if not (gap(lo) > 0 > gap(hi)):
        return math.nan
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if gap(mid) > 0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-14 * depth:
            break
    return 0.5 * (lo + hi)


def effective_coefficient(c_rough, depth, slope, a, b, ks, r0, g=G):
    """E25: C_e = d_e / r0 with d_e from E24."""
    return effective_distance(c_rough, depth, slope, a, b, ks, g) / r0


def c_rough_for_n(n, depth, slope, dx, alpha, r0=None, c_e=C_E, velocity=None, g=G):
    """E31: the C_rough that gives Manning n at depth H.

    C_rough = g (H - C_e r0) n^2 / H^(4/3)
              * [(a (ln(H/k_s) - 1) + b) / (a (ln(C_e r0/k_s) - 1) + b)]^2

    with k_s from E12, a from E28 (v* from E10, D_a = dx / H), b from E23
    (V from E8 unless given) and r0 = dx (the Lennard-Jones range).
    """
    r0 = dx if r0 is None else r0
    ks = ks_from_n(n, depth, g)
    v = manning_n(depth, 1.0, slope) / n if velocity is None else velocity   # E8: V = H^(2/3) S0^(1/2) / n
    a = log_law_a(shear_velocity(depth, slope, g), alpha, discretisation_number(dx, depth))
    b = log_law_b(v, a, depth, ks)
    d_e = c_e * r0
    ratio = (a * (np.log(depth / ks) - 1.0) + b) / (a * (np.log(d_e / ks) - 1.0) + b)
    return g * (depth - d_e) * n * n / depth ** (4.0 / 3.0) * ratio * ratio


# ------------------------------------------------- the model's own relation (not the paper's)
# In steady uniform flow the bed carries the weight's pull (E7), and mpisph's bed
# is the friction of E17 on the fluid particles within r0 of it (the "band"):
#     (H / dx^2) g S0 = N_b C_rough <v_b^2> / r0      per metre of bed,
# H / dx^2 particles in all, N_b in the band, <v_b^2> their mean square speed.
# With k_b = N_b dx^2 / r0 (the band's rows) and v_b = V - Delta v* (the band
# slower than the mean by Delta shear velocities):
#     C_rough = g H S0 / (k_b (V - Delta v*)^2).
# k_b and Delta(D_a) are properties of the calibrated model (Gaussian,
# h = 1.5 dx, alpha = 0.01, c_s = 10 x 1.3 V, no regularisation), measured on
# its periodic reaches, not taken from the paper: scripts/paper/friction_balance.py
# measures them from docs/alpha_law.csv and docs/table1_2026-12-16.csv and checks them on
# reaches it did not use (docs/log/calibrate.md).
BAND_ROWS = 1.75                 # k_b: fluid particles within r0 of the bed, in rows
BAND_DEFICIT = (0.1370, 1.3335)   # Delta = c D_a^-p: a least-squares fit of ln Delta on ln D_a
BAND_FIT_RANGE = {"d_a": (0.042, 0.25), "alpha": (0.001, 0.03)}   # where it was measured and checked
# Below this D_a the relation missed most of the reaches it was checked on
# (Table 1 rows run after the fit; docs/log/calibrate.md): Delta(D_a) rests on one
# fitting reach there.
BAND_CHECKED_D_A_MIN = 0.06


def band_deficit(d_a, coef=BAND_DEFICIT):
    """Delta = (V - v_b) / v* of the calibrated model at discretisation D_a."""
    c, p = coef
    return c * d_a ** -p


def band_speed(c_rough, depth, slope, k_b=BAND_ROWS, g=G):
    """v_b = sqrt(g H S0 / (k_b C_rough)): the band's r.m.s. speed that
    balances the pull (E7 with E17)."""
    return np.sqrt(g * depth * slope / (k_b * c_rough))


def c_rough_for_band(n, depth, slope, k_b, deficit, velocity=None, g=G):
    """g H S0 / (k_b (V - deficit v*)^2): the C_rough that gives Manning n at
    depth H for a band of k_b rows whose deficit is known; V from E8 unless
    given.  NaN where the band would not move forwards (V <= deficit v*)."""
    v = manning_n(depth, 1.0, slope) / n if velocity is None else velocity
    v_b = v - deficit * shear_velocity(depth, slope, g)
    return g * depth * slope / (k_b * v_b * v_b) if v_b > 0 else math.nan


def c_rough_balance(n, depth, slope, dx, velocity=None, k_b=BAND_ROWS, coef=BAND_DEFICIT, g=G):
    """The C_rough that gives Manning n at depth H in the calibrated model's
    periodic reaches: c_rough_for_band with k_b and Delta(D_a) as measured."""
    return c_rough_for_band(n, depth, slope, k_b, band_deficit(dx / depth, coef), velocity, g)


def balance_step(c_rough, velocity, target_velocity, depth, slope, k_b=BAND_ROWS, g=G):
    """The next C_rough of ``mpisph calibrate``: a reach at C_rough ran at V;
    keep its measured deficit V - v_b and ask for V_target:
    C' = C (v_b / (v_b + V_target - V))^2.  NaN where the band would stop."""
    v_b = band_speed(c_rough, depth, slope, k_b, g)
    v_new = v_b + target_velocity - velocity
    return c_rough * (v_b / v_new) ** 2 if v_new > 0 else math.nan


# The Manning bed (mpisph.effects.manning) takes the target's n as its
# coefficient: its stress is E8's, so no relation stands between them
# (docs/log/channels.md measures what the flow then gives).
MANNING_IN_OVER_N = 1.0


def design(q, n, slope, alpha=None, dx=None, c_e=C_E, g=G):
    """Everything ``mpisph design`` prints, as a dict.

    Give alpha (default 0.01) to get the dx of E30, or dx to get the alpha of
    E30; give both to check a choice (the similarity number says how far it
    is from 1).
    """
    depth = float(normal_depth(q, n, slope))
    velocity = q / depth
    if dx is None:
        alpha = 0.01 if alpha is None else alpha
        dx = float(dx_for_similarity(depth, alpha))
    elif alpha is None:
        alpha = float(alpha_for_similarity(dx / depth))
        if alpha < 0:
            alpha = 0.0
    d_a = dx / depth
    u_star = float(shear_velocity(depth, slope, g))
    ks = float(ks_from_n(n, depth, g))
    a = float(log_law_a(u_star, alpha, d_a))
    b = float(log_law_b(velocity, a, depth, ks))
    e31 = float(c_rough_for_n(n, depth, slope, dx, alpha, c_e=c_e, velocity=velocity, g=g))
    balance = float(c_rough_balance(n, depth, slope, dx, velocity=velocity, g=g))
    # C_rough: the model's own relation where it gives one, E31 where it does not
    c_rough, source = (balance, "balance") if balance > 0 else (e31, "E31")
    return dict(q=q, n=n, slope=slope, depth=depth, velocity=velocity, froude=velocity / math.sqrt(g * depth),
                alpha=float(alpha), dx=float(dx), d_a=float(d_a), similarity=float(similarity_number(alpha, d_a)),
                u_star=u_star, ks=ks, a=a, b=b, c_e=c_e, c_rough=c_rough, c_rough_from=source,
                c_rough_e31=e31, c_rough_balance=balance, manning_in=MANNING_IN_OVER_N * n)
