"""Uniform-flow relations and the calibration of the friction wall (METHOD.md sections 6-7).

Plain functions of floats (numpy arrays work too), SI units, 2D channels of
unit width with no side-wall friction, so the hydraulic radius R_h is the
depth H.  Each function cites the paper's equation.

The design chain a user follows (``mpisph design``):

    q, n, S0  --E8-->  normal depth H and velocity V
    H, alpha  --E30--> dx (D_a = kappa / C_alpha), or dx --E30--> alpha
    n, H      --E12--> k_s;  H, S0 --E10--> v*;  E28 --> a;  E23 --> b
    everything --E31--> C_rough (with C_e of E25, 1.74 by default)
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
    return dict(q=q, n=n, slope=slope, depth=depth, velocity=velocity, froude=velocity / math.sqrt(g * depth),
                alpha=float(alpha), dx=float(dx), d_a=float(d_a), similarity=float(similarity_number(alpha, d_a)),
                u_star=u_star, ks=ks, a=a, b=b, c_e=c_e,
                c_rough=float(c_rough_for_n(n, depth, slope, dx, alpha, c_e=c_e, velocity=velocity, g=g)))
