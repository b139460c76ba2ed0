"""mpisph.cost: a fed channel is priced from the ladder's fit, its filling
phase and its full phase; other scenes from the bench's rate."""
import pytest

from mpisph import cost
from mpisph.scene import load
from conftest import CASES


def test_a_fed_channel_is_priced_by_its_two_phases(monkeypatch):
    """N grows from 0 to N_full while the front runs L at the inflow's speed,
    then stays: the price is steps t0 + N_full steps (1 - t_fill / 2 T) / R."""
    sc = load(CASES / "channel_demo.toml")
    monkeypatch.setitem(cost.FED_RATES_2RANKS, (sc.particles.kernel, sc.particles.h_over_dx), (1e-3, 2e6))
    e = cost.estimate(sc)
    length = min(sc.outflow.x_m, sc.domain.x_max_m) - sc.inflow.x_m
    fill = length / (sc.inflow.discharge_m2s / sc.inflow.depth_m)
    want = e["steps"] * 1e-3 + e["n_fluid"] * e["steps"] * (1 - 0.5 * fill / sc.time.end_s) / 2e6
    assert e["model"] == "fed channel (ladder fit)"
    assert e["est_seconds_2ranks"] == pytest.approx(want, rel=1e-12)
    assert e["est_seconds_1core"] == pytest.approx(want * cost.SPEEDUP_2RANKS, rel=1e-12)
    # a scene without an inflow keeps the bench's rate
    still = cost.estimate(load(CASES / "still_water.toml"))
    assert still["model"] == "bench rate"


def test_a_kernel_the_ladder_did_not_fit_keeps_the_bench_rate(monkeypatch):
    sc = load(CASES / "channel_demo.toml")
    monkeypatch.setattr(cost, "FED_RATES_2RANKS", {})
    e = cost.estimate(sc)
    assert e["model"] == "bench rate"
    assert e["est_seconds_2ranks"] == pytest.approx(e["est_seconds_1core"] / cost.SPEEDUP_2RANKS, rel=1e-12)
