"""scripts/paper/band_split.py's split of a reach's n error into the depth, the
friction band and the flow above it, on numbers worked by hand."""
import math

import pytest

from conftest import script


def paper(k_b=1.3, z_b=0.09, c_rough=0.004, depth=1.0, n=0.02, a=0.5, ks=0.01, slope=0.01, g=9.81):
    """A made-up paper row whose E19 profile puts the band speed of k_b rows
    (E7 with E17) at height z_b."""
    v_b = math.sqrt(g * depth * slope / (k_b * c_rough))
    return dict(c_rough=c_rough, depth_m=depth, manning_n=n, a_ms=a, ks_m=ks,
                b_ms=v_b - a * math.log(z_b / ks))


def test_parts_worked_by_hand():
    bs = script("band_split")
    p = paper()
    v_p = 1.0 ** (2 / 3) * 0.1 / 0.02                       # E8 at H_p = 1 m: 5 m/s
    vb_p = math.sqrt(9.81 * 0.01 / (1.3 * 0.004))
    # a reach at the paper's depth whose band is e^-0.1 slower and whose mean is e^-0.04 slower
    s = bs.split(1.0, v_p * math.exp(-0.04), vb_p * math.exp(-0.1), 0.09, p, 0.01)
    assert s["vb_p"] == pytest.approx(vb_p, rel=1e-12) and s["v_p"] == pytest.approx(v_p, rel=1e-12)
    assert s["k_b_paper"] == pytest.approx(1.3, rel=1e-12)
    assert s["depth"] == pytest.approx(0.0, abs=1e-12)
    assert s["band"] == pytest.approx(0.1, rel=1e-12)
    assert s["above"] == pytest.approx(-0.06, rel=1e-10)     # its flow above the band adds more
    assert s["total"] == pytest.approx(0.04, rel=1e-10)
    assert s["n_error"] == pytest.approx(math.exp(0.04) - 1, rel=1e-10)
    # a reach 10 % deeper whose band and mean both move as the paper's would
    # under its bed stress (x 1.1^(1/2)): only the depth part, ln(1.1) / 6
    s = bs.split(1.1, v_p * 1.1 ** 0.5, vb_p * 1.1 ** 0.5, 0.09, p, 0.01)
    assert (s["depth"], s["band"], s["above"]) == pytest.approx((math.log(1.1) / 6, 0.0, 0.0), abs=1e-12)
    assert s["depth"] + s["band"] + s["above"] == pytest.approx(s["total"], rel=1e-12)


def test_a_folder_without_a_run_is_a_clear_error(tmp_path, capsys):
    assert script("band_split").main([str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "band_split.py: error:" in err and str(tmp_path / "none") in err and "Traceback" not in err
