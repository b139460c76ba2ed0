"""``mpisph design``: the printed design follows the calibration relations,
warns where the paper's calibration does not reach, and writes valid scenes."""
import re

import pytest

from mpisph import calibration as cal
from mpisph.scene import load
from conftest import ROOT, cli


def flat(out):
    """The output with its wrapped lines joined (the plain summary wraps at 100 characters)."""
    return " ".join(out.split())


def value(out, label):
    m = re.search(label + r"\s*=\s*([-0-9.e+]+)", out)
    assert m, f"{label} not in:\n{out}"
    return float(m.group(1))


def test_design_prints_the_chain(tmp_path):
    """--verbose: the calibration chain at E30's dx (alpha 0.01, D_a = kappa / 8)."""
    h = cal.normal_depth(20, 0.02, 0.01)
    dx = float(f"{cal.dx_for_similarity(h, 0.01):.3g}")
    r = cli(["design", "--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--model", "paper", "--dx", dx,
             "--verbose", "--write-scene", tmp_path / "s.toml"])
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert value(out, "H") == pytest.approx(h, rel=1e-3)
    assert value(out, "V") == pytest.approx(20 / h, rel=1e-3)
    assert value(out, "dx") == pytest.approx(0.05 * h, rel=5e-3)
    assert value(out, "C_alpha D_a / kappa") == pytest.approx(1.0, rel=5e-3)
    c = value(out, "C_rough")
    # the calibrated model's band balance, with E31 printed beside it
    assert c == pytest.approx(cal.c_rough_balance(0.02, h, 0.01, dx), rel=1e-3)
    e31 = re.search(r"E31 \(the paper's relation, C_e = 1.74\) gives ([-0-9.e+]+)", out)
    assert e31, out
    assert float(e31.group(1)) == pytest.approx(cal.c_rough_for_n(0.02, h, 0.01, dx, 0.01), rel=1e-3)
    assert "cost    400 m" in out and "cost   1500 m" in out and "h on 1 core" in out
    # E30's D_a 0.05 lies below the range where the band balance passed its checks, and below the ladder's
    text = flat(out)
    assert "below D_a 0.06 the band balance missed most of the reaches it was checked on" in text
    assert "lies outside the measured" in text
    sc = load(tmp_path / "s.toml")                        # a valid scene
    assert sc.domain.periodic_x and "friction" in sc.effects
    assert sc.walls.c_rough == pytest.approx(c, rel=1e-3)
    assert sc.particles.dx_m == pytest.approx(dx, rel=1e-6)
    assert sc.fluid[0].y_max_m - sc.fluid[0].y_min_m == pytest.approx(h, abs=sc.particles.dx_m)
    assert sc.physics.gravity_m_s2[0] / -sc.physics.gravity_m_s2[1] == pytest.approx(0.01, rel=1e-6)


def test_design_speaks_plainly():
    """Without --verbose: no line over 100 characters, the critical depth and
    the regime in words, the particles across the depth, the rung that backs
    the choice and the cost of the 400 m and 1500 m channels."""
    r = cli(["design", "--discharge", 20, "--manning", 0.02, "--slope", 0.01])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert max(len(ln) for ln in lines) <= 100 and len(lines) <= 14, r.stdout
    text = flat(r.stdout)
    yc = (20 ** 2 / 9.81) ** (1 / 3)
    assert f"critical depth {yc:.3f} m" in text and "supercritical" in text
    assert "particles across the depth" in text and "ladder rung" in text
    assert "400 m" in text and "1500 m" in text
    assert "E30" not in text and "C_rough" not in text           # the paper wall's chain is --verbose's
    sub = cli(["design", "--discharge", 5, "--manning", 0.03, "--slope", 0.002])
    assert "subcritical" in flat(sub.stdout)


def test_design_writes_the_manning_bed_at_the_target_n_by_default(tmp_path):
    """The default scene's bed is the Manning bed with the target's n, and
    none of the paper wall's C_rough warnings is printed for it."""
    r = cli(["design", "--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--verbose",
             "--write-scene", tmp_path / "s.toml"])
    assert r.returncode == 0, r.stderr
    sc = load(tmp_path / "s.toml")
    assert "manning_friction" in sc.effects and "friction" not in sc.effects
    assert sc.walls.manning_n == pytest.approx(0.02 * cal.MANNING_IN_OVER_N, rel=1e-6)
    assert value(r.stdout, "n_in") == pytest.approx(sc.walls.manning_n, rel=1e-4)
    plain = r.stdout.split("\n\n")[0]
    assert "C_rough" not in plain and "band balance" not in plain


def test_design_writes_the_ladders_settings_and_prices_them(tmp_path):
    """The step and arithmetic that passed the ladder (docs/log/accuracy_cost.md)
    are written into the scene: Courant 0.3 and the float32 pair loop; the
    scene defaults stay 0.2 and float64. mpisph.cost prices the float32 step at
    its measured speed-up over float64, and design's 400 m price is that of
    the scene it writes."""
    from mpisph import cost
    r = cli(["design", "--discharge", 5, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--scene-kind", "channel",
             "--scene-length", 400, "--verbose", "--write-scene", tmp_path / "c.toml"])
    assert r.returncode == 0, r.stderr
    sc = load(tmp_path / "c.toml")
    assert sc.time.cfl == 0.3 and sc.particles.pair_float == "float32"
    e32 = cost.estimate(sc)
    sc.particles.pair_float = "float64"
    e64 = cost.estimate(sc)
    assert cost.PAIR_FLOAT_SPEEDUP["float32"] > 1
    assert e32["est_seconds_1core"] == pytest.approx(e64["est_seconds_1core"] / cost.PAIR_FLOAT_SPEEDUP["float32"],
                                                     rel=1e-12)
    hours = float(re.search(r"cost    400 m .* about ([0-9.e+]+) h on 1 core", r.stdout).group(1))
    assert hours == pytest.approx(e32["est_seconds_1core"] / 3600, rel=5e-3)
    plain = load(ROOT / "cases" / "channel_small.toml")
    assert plain.particles.pair_float == "float64"


def test_design_channel_scene_with_inflow(tmp_path):
    r = cli(["design", "--discharge", 5, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1,
             "--scene-kind", "channel", "--scene-length", 60, "--inflow-depth-ratio", 0.8,
             "--write-scene", tmp_path / "c.toml"])
    assert r.returncode == 0, r.stderr
    sc = load(tmp_path / "c.toml")
    assert {"inflow", "outflow", "manning_friction"} <= set(sc.effects)
    assert sc.inflow.discharge_m2s == 5 and sc.outflow.x_m == pytest.approx(60)
    # fed at 80 % of the normal depth, in whole rows; c_s from the faster of the inflow and the flow
    h = cal.normal_depth(5, 0.02, 0.01)
    assert sc.inflow.depth_m == pytest.approx(round(0.8 * h / 0.1) * 0.1)
    assert sc.physics.max_speed_m_s == pytest.approx(1.3 * 5 / sc.inflow.depth_m, rel=1e-3)
    assert sc.checkpoint.interval_s == pytest.approx(sc.time.end_s / 8, rel=1e-3)
    from mpisph import design as des
    assert sc.outflow.buffer_m == pytest.approx(des.OUTFLOW_BUFFER_SUPPORTS * 3 * des.H_OVER_DX * 0.1)
    r2 = cli(["design", "--discharge", 5, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--scene-kind", "channel",
              "--scene-length", 60, "--outflow-buffer", 0.3, "--write-scene", tmp_path / "b.toml"])
    assert r2.returncode == 0, r2.stderr
    assert load(tmp_path / "b.toml").outflow.buffer_m == pytest.approx(0.3)
    assert "hydrostatic_reinit" not in load(tmp_path / "b.toml").effects
    # --reinit-every S: the re-initialisation at the literal surface every S s of the Courant step
    r3 = cli(["design", "--discharge", 5, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--scene-kind", "channel",
              "--scene-length", 60, "--reinit-every", 2, "--write-scene", tmp_path / "r.toml"])
    assert r3.returncode == 0, r3.stderr
    from mpisph.cost import estimate
    sr = load(tmp_path / "r.toml")
    assert "hydrostatic_reinit" in sr.effects and sr.hydrostatic_reinit.level_weight == 0
    assert sr.hydrostatic_reinit.period_steps * estimate(sr)["dt"] == pytest.approx(2.0, rel=1e-3)
    # --dx alone: alpha stays where the fed channels were validated, and nothing warns about it
    assert sc.physics.alpha == 0.01 and "alpha" not in " ".join(ln for ln in r.stdout.splitlines()
                                                                  if ln.startswith("warning"))
    r4 = cli(["design", "--discharge", 5, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--alpha", 0.003])
    assert "validated at alpha 0.01 only" in flat(r4.stdout)


def test_design_warns_outside_the_calibration():
    # the paper's Figure 8 case q = 120 at dx = 0.1: C_alpha D_a = 0.18, far below 1
    r = cli(["design", "--discharge", 120, "--manning", 0.0098, "--slope", 0.01, "--dx", 0.1, "--alpha", 0.01,
             "--model", "paper"])
    assert r.returncode == 0, r.stderr
    assert "E30 similarity number" in flat(r.stdout) and "too viscous-smooth" in flat(r.stdout)
    assert "E12 gives k_s" in flat(r.stdout)                    # k_s = 3e-6 m: E31 unreliable
    r = cli(["design", "--discharge", 1, "--manning", 0.06, "--slope", 0.001, "--dx", 0.1, "--alpha", 0.01])
    assert "subcritical" in flat(r.stdout)


def test_design_warns_where_the_band_balance_failed_its_checks():
    # Table 1 row C_rough 0.002, q 20 (n 0.0148, H 1.91 m): D_a 0.052, inside the fitted range but
    # below the checked one; the row q 2 of the same C_rough (D_a 0.2) gets no such warning
    deep = cli(["design", "--discharge", 20, "--manning", 0.0148, "--slope", 0.01, "--dx", 0.1, "--alpha", 0.01,
                "--model", "paper"])
    shallow = cli(["design", "--discharge", 2, "--manning", 0.01547, "--slope", 0.01, "--dx", 0.1, "--alpha", 0.01,
                   "--model", "paper"])
    assert deep.returncode == 0 == shallow.returncode, deep.stderr + shallow.stderr
    assert cal.BAND_FIT_RANGE["d_a"][0] < 0.1 / 1.909 < cal.BAND_CHECKED_D_A_MIN
    assert "below D_a 0.06 the band balance missed" in flat(deep.stdout)
    assert "band balance missed" not in flat(shallow.stdout) and "band balance was measured" not in flat(shallow.stdout)


def test_design_never_leaves_the_ladder_without_saying_so():
    """design's own dx lies inside the D_a the ladder measured, for either
    bed; a --dx outside it is warned about with the range of dx to choose
    from, and the nearest rung is named."""
    from mpisph.design import measured_range
    lo, hi = measured_range()
    h = cal.normal_depth(20, 0.02, 0.01)
    for model in ("manning", "paper"):
        r = cli(["design", "--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--model", model, "--verbose"])
        assert r.returncode == 0, r.stderr
        assert lo * 0.95 <= value(r.stdout, "D_a = dx/H") <= hi * 1.05
        assert "lies outside the measured" not in flat(r.stdout)
    fine = cli(["design", "--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--dx", 0.05])
    assert f"D_a {0.05 / h:.3g} lies outside the measured" in flat(fine.stdout)
    assert "nearest measured: ladder rung" in flat(fine.stdout)


def test_design_picks_the_cheapest_rung_within_the_tolerance():
    """The rung design picks is within --tolerance in n, and no cheaper
    measured rung is; a tolerance no rung meets picks the most accurate one
    and says so."""
    from mpisph import design as des
    for tol in (1.0, 2.0, 3.0, 5.0):
        rung, met = des.choose(tol)
        if met:
            assert abs(rung.n_err_pct) <= tol
            assert not any(abs(r.n_err_pct) <= tol and r.wall_h < rung.wall_h for r in des.LADDER)
    rung, met = des.choose(0.01)
    assert not met and rung == min(des.LADDER, key=lambda r: abs(r.n_err_pct))
    r = cli(["design", "--discharge", 7.26, "--manning", 0.026, "--slope", 0.01, "--tolerance", 0.01])
    assert "no measured rung is within 0.01 %" in flat(r.stdout)
    d, st = des.plan(7.26, 0.026, 0.01, 3.0)
    best, _ = des.choose(3.0)
    assert (st["kernel"], st["h_over_dx"]) == (best.kernel, best.h_over_dx)
    assert d["d_a"] == pytest.approx(best.d_a, rel=5e-3) and d["alpha"] == 0.01


def test_the_ladder_in_design_is_the_measured_one():
    """mpisph.design.LADDER holds the rows of docs/channel_accuracy_cost.csv
    (and M4L, the D_a 0.068 channel of docs/log/channels.md)."""
    import csv
    from mpisph import design as des
    rows = list(csv.DictReader(open(ROOT / "docs" / "channel_accuracy_cost.csv")))
    assert len(rows) >= 1
    by_name = {r.name: r for r in des.LADDER}
    for row in rows:
        rung = by_name[row["name"]]
        assert (rung.kernel, rung.h_over_dx) == (row["kernel"], float(row["h_over_dx"]))
        assert rung.d_a == pytest.approx(float(row["d_a"]), abs=6e-3)
        n_err = 100 * (float(row["n"]) / float(row["n_target"]) - 1)
        h_err = 100 * (float(row["depth_m"]) / float(row["depth_target_m"]) - 1)
        assert rung.n_err_pct == pytest.approx(n_err, abs=0.006)
        assert rung.depth_err_pct == pytest.approx(h_err, abs=0.006)
        assert rung.wall_h == pytest.approx(float(row["wall_h"]), abs=0.006)
    assert set(by_name) - {r["name"] for r in rows} <= {"M4L"}


@pytest.mark.parametrize("args,msg", [
    (["--discharge", 0, "--manning", 0.02, "--slope", 0.01], "--discharge must be > 0"),
    (["--discharge", 20, "--manning", -1, "--slope", 0.01], "--manning must be > 0"),
    (["--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--dx", 0], "--dx must be > 0"),
    (["--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--alpha", -0.1], "--alpha must be >= 0"),
    (["--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--tolerance", 0], "--tolerance must be > 0"),
])
def test_design_bad_input(args, msg):
    r = cli(["design"] + args)
    assert r.returncode == 2 and msg in r.stderr, (r.returncode, r.stderr)


def test_scene_text_carries_the_kernel(tmp_path):
    # scripts/paper/table1.py --kernel and the reach ladders of scripts/bench/accuracy_cost.py write the kernel
    # into the reach; the default is the calibrated Gaussian, whose scene names no kernel
    from mpisph import design as des
    d = cal.design(2.0, 0.0213, 0.01, alpha=0.01, dx=0.1)
    for kernel, hdx in (("gaussian", des.H_OVER_DX), ("wendland_c2", 2.0)):
        path = tmp_path / f"{kernel}.toml"
        path.write_text(des.scene_text(d, "periodic", 8.0, h_over_dx=hdx, kernel=kernel))
        sc = load(path)
        assert (sc.particles.kernel, sc.particles.h_over_dx) == (kernel, hdx)
    assert "kernel" not in des.scene_text(d, "periodic", 8.0)


@pytest.mark.parametrize("model", ["manning", "paper"])
def test_a_designed_channel_runs(tmp_path, model):
    """The channel scene ``design`` writes runs: 30 steps with inflow on both
    beds, the water entering at the designed discharge."""
    scene = tmp_path / "c.toml"
    r = cli(["design", "--discharge", 1, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--model", model,
             "--scene-kind", "channel", "--scene-length", 20, "--inflow-depth-ratio", 0.8, "--write-scene", scene])
    assert r.returncode == 0, r.stderr
    run = cli(["run", scene, "--out", tmp_path / "run", "--stop-after-steps", "30"], timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    import json
    marker = json.loads((tmp_path / "run" / "run.json").read_text())
    assert marker["status"] == "stopped" and marker["step"] == 30


def test_design_writes_a_subcritical_channel_with_its_controls(tmp_path):
    """A subcritical target (Froude 0.54) gets the subcritical inlet, an
    outlet holding the normal depth in a buffer, the channel full from the
    start, and a sound speed of 10 (V + sqrt(g H)); the summary no longer
    speaks of a free overfall.  The scene loads."""
    import tomllib
    path = tmp_path / "river.toml"
    r = cli(["design", "--discharge", 5, "--manning", 0.03, "--slope", 0.002, "--scene-kind", "channel",
             "--scene-length", 300, "--write-scene", path])
    assert r.returncode == 0, r.stderr
    assert "overfall" not in r.stdout and 'outflow.stage = "normal"' in flat(r.stdout)
    d = tomllib.loads(path.read_text())
    h = cal.normal_depth(5, 0.03, 0.002)
    assert d["inflow"]["control"] == "subcritical" and d["outflow"]["stage"] == "normal"
    assert d["outflow"]["buffer_m"] > 0 and d["fluid"]
    v = 5 / h
    assert d["physics"]["max_speed_m_s"] == pytest.approx(v + (9.81 * h) ** 0.5, rel=1e-3)
    load(path)
    steep = cli(["design", "--discharge", 20, "--manning", 0.02, "--slope", 0.01, "--scene-kind", "channel",
                 "--write-scene", tmp_path / "steep.toml"])
    s = tomllib.loads((tmp_path / "steep.toml").read_text())
    assert steep.returncode == 0 and "control" not in s["inflow"] and "stage" not in s["outflow"]
