"""The calibration relations (E7-E13, E19-E31) against hand-worked values and
the paper's Table 1 (cases/reference)."""
import math

import numpy as np
import pytest

from mpisph import calibration as cal
from mpisph import reference as ref

S0 = 0.01


def table1():
    return ref.paper_rows(1)


def row(c_rough, q):
    return ref.paper_row(1, c_rough, q)


def test_manning_n_by_hand():
    # E8: H = 2.0 m, V = 5.0 m/s, S0 = 0.01: n = 2^(2/3) * 0.1 / 5 = 1.587401 * 0.02
    assert cal.manning_n(2.0, 5.0, S0) == pytest.approx(0.0317480, rel=1e-5)
    # and the friction slope of that flow is S0 again
    assert cal.friction_slope(2.0, 5.0, cal.manning_n(2.0, 5.0, S0)) == pytest.approx(S0, rel=1e-12)


def test_normal_depth_inverts_manning():
    for q, n in ((1.0, 0.02), (20.0, 0.0212), (120.0, 0.0098)):
        h = cal.normal_depth(q, n, S0)
        assert cal.manning_n(h, q / h, S0) == pytest.approx(n, rel=1e-12)
    # by hand: q = 20, n = 0.02: H = (20 * 0.02 / 0.1)^0.6 = 4^0.6 = 2.297397
    assert cal.normal_depth(20.0, 0.02, S0) == pytest.approx(2.297397, rel=1e-6)


def test_shear_velocity_and_stress_by_hand():
    # E10: v* = sqrt(9.81 * 2.354 * 0.01) = 0.48054; the row gives 0.480
    assert cal.shear_velocity(2.354, S0) == pytest.approx(0.48054, rel=1e-4)
    assert cal.shear_velocity(2.354, S0) == pytest.approx(row(0.008, 20)["u_star_ms"], rel=0.01)
    # E7: tau_b = 1000 * 9.81 * 2.354 * 0.01 = 230.93 Pa = rho v*^2
    assert cal.bed_stress(2.354, S0) == pytest.approx(230.9274, rel=1e-6)
    assert cal.bed_stress(2.354, S0) == pytest.approx(1000 * cal.shear_velocity(2.354, S0) ** 2, rel=1e-12)


def test_e12_round_trip_and_table():
    for n, h in ((0.0212, 2.354), (0.0078, 0.57), (0.0175, 6.348)):
        ks = cal.ks_from_n(n, h)
        assert cal.n_from_ks(ks, h) == pytest.approx(n, rel=1e-12)
    # by hand: k_s = 11 * 2.354 * exp(-0.4 * 2.354^(1/6) / (0.0212 * sqrt(9.81)))
    by_hand = 25.894 * math.exp(-0.4 * 1.153368 / (0.0212 * 3.132092))
    assert cal.ks_from_n(0.0212, 2.354) == pytest.approx(by_hand, rel=1e-4)
    # Table 1 k_s (metres) where E12 is well conditioned (C_rough >= 0.003)
    for c, q in ((0.003, 5), (0.004, 2), (0.004, 5), (0.008, 5), (0.008, 20)):
        r = row(c, q)
        assert cal.ks_from_n(r["manning_n"], r["depth_m"]) == pytest.approx(r["ks_m"], rel=0.12), (c, q)
    # E11 and E12 are the same law: V from E11 with k_s of E12 is the Manning V
    h, n = 2.354, 0.0212
    v = cal.mean_velocity_log_law(cal.ks_from_n(n, h), h, S0)
    assert cal.manning_n(h, v, S0) == pytest.approx(n, rel=1e-12)


def test_similarity_relations():
    assert cal.c_alpha(0.01) == pytest.approx(8.0)               # E29, E26: a = v* / (8 D_a)
    assert cal.log_law_a(0.48, 0.01, 0.05) == pytest.approx(0.48 / 0.4)
    # E27: at alpha = 0.01 the log-law slope a / v* is 1/kappa when D_a = 0.05
    assert cal.similarity_number(0.01, 0.05) == pytest.approx(1.0)
    assert cal.dx_for_similarity(2.0, 0.01) == pytest.approx(0.1)
    assert cal.alpha_for_similarity(0.05) == pytest.approx(0.01)
    assert cal.alpha_for_similarity(0.2) < 0                        # too coarse for any alpha


@pytest.mark.parametrize("c,q", [(0.0005, 5), (0.001, 5), (0.002, 2), (0.003, 5), (0.004, 2), (0.006, 10),
                                 (0.008, 20)])
def test_e24_reproduces_table_c_e(c, q):
    r = row(c, q)
    ce = cal.effective_coefficient(c, r["depth_m"], S0, r["a_ms"], r["b_ms"], r["ks_m"], r0=0.1)
    assert ce == pytest.approx(r["c_e"], rel=0.08)


def test_e24_root_is_a_stress_balance():
    r = row(0.003, 5)
    d = cal.effective_distance(0.003, r["depth_m"], S0, r["a_ms"], r["b_ms"], r["ks_m"])
    lhs = 9.81 * (r["depth_m"] - d) * S0
    rhs = 0.003 * cal.log_profile(d, r["a_ms"], r["b_ms"], r["ks_m"]) ** 2
    assert lhs == pytest.approx(rhs, rel=1e-9)


def test_e31_is_the_layer_mean_stress_balance():
    """E31 rearranged: C_rough (a (ln(d_e/k_s) - 1) + b)^2 = g (H - d_e) S0,
    since a (ln(H/k_s) - 1) + b = V (E23) and n^2 / H^(4/3) = S0 / V^2 (E8)."""
    h, n, dx, alpha = 2.354, 0.0212, 0.1, 0.01
    c = cal.c_rough_for_n(n, h, S0, dx, alpha)
    ks = cal.ks_from_n(n, h)
    a = cal.log_law_a(cal.shear_velocity(h, S0), alpha, dx / h)
    b = cal.log_law_b(h ** (2 / 3) * 0.1 / n, a, h, ks)
    d_e = cal.C_E * dx
    assert c * (a * (math.log(d_e / ks) - 1) + b) ** 2 == pytest.approx(9.81 * (h - d_e) * S0, rel=1e-12)
    # the row C_rough = 0.008, q = 20 (the paper's Figure 3 case): within 25 %
    assert c == pytest.approx(0.008, rel=0.25)


def test_e31_recovers_table_only_roughly():
    """docs/method.md section 7: E31 with Table 1's own H and n recovers C_rough to about 20 %
    (median); this is why ``mpisph calibrate`` iterates."""
    err = [cal.c_rough_for_n(r["manning_n"], r["depth_m"], S0, 0.1, 0.01) / r["c_rough"] - 1 for r in table1()]
    med = np.median(np.abs(err))
    assert 0.1 < med < 0.3, med


@pytest.mark.parametrize("q,target", [(5, 1.17), (40, 0.35), (120, 0.18)])
def test_design_similarity_against_figure_8(q, target):
    """The paper's Figure 8 cases (C_rough = 0.001, dx = 0.1 m, alpha = 0.01):
    C_alpha D_a = 1.17, 0.35, 0.18 at q = 5, 40, 120."""
    n = row(0.001, q)["manning_n"]
    d = cal.design(q, n, S0, alpha=0.01, dx=0.1)
    assert d["similarity"] * cal.KAPPA == pytest.approx(target, rel=0.06)
    # and the dx E30 recommends brings the number to 1
    rec = cal.design(q, n, S0, alpha=0.01)
    assert rec["similarity"] == pytest.approx(1.0, rel=1e-12)
    assert rec["dx"] == pytest.approx(cal.KAPPA / 8.0 * d["depth"], rel=1e-12)


# --------------------------------------- the calibrated model's band balance (not the paper's)
def test_band_balance_is_e7_with_e17():
    """c_rough_balance puts the band at v_b = V - Delta v*, and at that C_rough
    the band's E17 friction, k_b C v_b^2 per unit area, is the pull g H S0 (E7)."""
    h, n, dx = 0.6, 0.0213, 0.1
    v = cal.manning_n(h, 1.0, S0) / n
    c = cal.c_rough_balance(n, h, S0, dx)
    v_b = cal.band_speed(c, h, S0)
    assert v_b == pytest.approx(v - cal.band_deficit(dx / h) * cal.shear_velocity(h, S0), rel=1e-12)
    assert cal.BAND_ROWS * c * v_b ** 2 == pytest.approx(9.81 * h * S0, rel=1e-12)
    # rougher target, larger C_rough; no C_rough where the band would not move forwards
    assert cal.c_rough_balance(0.025, h, S0, dx) > c
    assert math.isnan(cal.c_rough_balance(n, h, S0, dx, velocity=0.5 * cal.band_deficit(dx / h)
                                          * cal.shear_velocity(h, S0)))


def test_balance_step_keeps_the_deficit():
    """One step from a reach that ran at V lands on the target V when the band's
    deficit V - v_b does not change with C_rough."""
    h, c1 = 0.6, 0.004
    deficit = 0.31
    v1 = cal.band_speed(c1, h, S0) + deficit
    target = 3.0
    c2 = cal.balance_step(c1, v1, target, h, S0)
    assert cal.band_speed(c2, h, S0) + deficit == pytest.approx(target, rel=1e-12)
    assert math.isnan(cal.balance_step(c1, v1, v1 - 2 * cal.band_speed(c1, h, S0), h, S0))


def friction_balance():
    """scripts/paper/friction_balance.py as a module."""
    from conftest import script
    return script("friction_balance")


BAND_RUN = dict(dx=0.1, length=8.0, c=0.004, g=9.81, s0=0.01)


def write_band_run(folder):
    """A made-up run: one snapshot of 6 rows of 80 columns over 8 m at
    dx = 0.1 (the lowest at y = 0.05, in the band y < r0), half a row more
    at y = 0.09, the band at 2 m/s and the rest at 3 m/s."""
    import json
    import h5py
    dx, g, s0 = BAND_RUN["dx"], BAND_RUN["g"], BAND_RUN["s0"]
    cols = np.arange(80) * dx + 0.05
    x = np.concatenate([np.tile(cols, 6), cols[::2]])
    y = np.concatenate([np.repeat(0.05 + dx * np.arange(6), 80), np.full(40, 0.09)])
    vx = np.where(y < dx, 2.0, 3.0)
    scene = {"particles": {"dx_m": dx}, "walls": {"c_rough": BAND_RUN["c"], "r0_over_dx": 1.0},
             "physics": {"gravity_m_s2": [g * math.sin(math.atan(s0)), -g * math.cos(math.atan(s0))]}}
    with h5py.File(folder / "profiles.h5", "w") as h:
        h.attrs["scene_json"] = json.dumps(scene)
    with h5py.File(folder / "snapshots.h5", "w") as h:
        p = h.create_group("snap_00000")
        p.attrs["time_s"] = 1.0
        for k, v in (("x", x), ("y", y), ("vx", vx), ("vy", np.zeros_like(x))):
            p[k] = v


def test_band_of_a_run_by_hand(tmp_path):
    """mpisph.analysis.band (friction_balance.py --band) on the made-up run."""
    from mpisph.analysis import band
    write_band_run(tmp_path)
    dx, g, s0, c = BAND_RUN["dx"], BAND_RUN["g"], BAND_RUN["s0"], BAND_RUN["c"]
    (b,) = band(tmp_path, 0.0, BAND_RUN["length"])
    depth = b["depth"]
    assert depth == pytest.approx(520 * dx * dx / BAND_RUN["length"], rel=1e-12)          # 0.65 m
    assert b["k_b"] == pytest.approx(1.5, rel=1e-12) and b["v_b"] == pytest.approx(2.0, rel=1e-12)
    assert b["velocity"] == pytest.approx((120 * 2.0 + 400 * 3.0) / 520, rel=1e-12)
    assert b["deficit"] == pytest.approx((b["velocity"] - 2.0) / math.sqrt(g * depth * s0), rel=1e-9)
    assert b["balance"] == pytest.approx(c * 1.5 * 4.0 / (g * depth * s0), rel=1e-9)
    assert b["d_a"] == pytest.approx(dx / depth, rel=1e-12)
    assert b["z_b"] == pytest.approx((80 * 0.05 + 40 * 0.09) / 120, rel=1e-12)


def test_band_of_water_at_rest_on_a_level_bed(tmp_path):
    """No slope: the band's rows and height are measured, the deficit and
    the balance (per v* and per pull, both zero) are NaN, not an error."""
    import json
    import h5py
    from mpisph.analysis import band
    write_band_run(tmp_path)
    with h5py.File(tmp_path / "profiles.h5", "r+") as h:
        sc = json.loads(h.attrs["scene_json"])
        sc["physics"]["gravity_m_s2"] = [0.0, -9.81]
        h.attrs["scene_json"] = json.dumps(sc)
    (b,) = band(tmp_path, 0.0, BAND_RUN["length"])
    assert b["k_b"] == pytest.approx(1.5, rel=1e-12) and b["slope"] == 0.0
    assert math.isnan(b["deficit"]) and math.isnan(b["balance"])


def test_band_constants_are_the_measured_ones():
    """BAND_ROWS and BAND_DEFICIT are what scripts/paper/friction_balance.py measures
    from the run tables in docs/ (to the figures written), and the relation
    recovers the C_rough of reaches it was not fitted on better than E31: the
    medians of |C / C_run - 1| over the leave-one-out fitting reaches and over
    the checking reaches are within 5 %, E31's beyond 10 %."""
    fb = friction_balance()
    kb_mean, kb_std, count = fb.band_rows()
    assert count >= 5 and round(kb_mean, 2) == cal.BAND_ROWS and kb_std < 0.05
    fitting = fb.fitting_reaches()
    coef = fb.fit(fitting, cal.BAND_ROWS)
    assert coef == pytest.approx(cal.BAND_DEFICIT, rel=1e-3)
    lo, hi = cal.BAND_FIT_RANGE["d_a"]
    assert min(r["d_a"] for r in fitting) == pytest.approx(lo, abs=5e-4)
    assert max(r["d_a"] for r in fitting) == pytest.approx(hi, abs=5e-4)
    coef_for = fb.left_out(fitting, cal.BAND_ROWS)
    loo = [fb.errors(r, cal.BAND_ROWS, coef_for(r)) for r in fitting]
    check = [fb.errors(r, cal.BAND_ROWS, coef) for r in fb.checking_reaches()]
    for errs in (loo, check):
        assert len(errs) >= 9
        assert np.median([abs(b) for b, _ in errs]) < 0.05
        assert np.median([abs(e) for _, e in errs]) > 0.10


def test_refits_do_not_beat_the_constants():
    """docs/log/calibrate.md's refits (friction_balance.py --refit): each form of
    Delta, fitted on all but one of the 22 Table 1 rows and the dx = 0.05 m
    reach, predicts the one left out with a median error within one point of
    the fixed constants' on the reaches they never saw, and misses the
    deepest row (0.006:40, D_a 0.030) by more than 50 %: the ill-conditioned
    end that the design warning covers."""
    fb = friction_balance()
    reaches, errs = fb.refit(cal.BAND_ROWS)
    assert len(reaches) == 23
    fixed = np.median([abs(fb.errors(r, cal.BAND_ROWS, cal.BAND_DEFICIT)[0]) for r in fb.checking_reaches()])
    deepest = [r["name"] for r in reaches].index("table1 0.006_40")
    assert reaches[deepest]["d_a"] < cal.BAND_CHECKED_D_A_MIN
    for e in errs.values():
        assert abs(np.median(np.abs(e)) - fixed) < 0.01
        assert int(np.argmax(np.abs(e))) == deepest and abs(e[deepest]) > 0.5
