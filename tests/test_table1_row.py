"""One row of the paper's Table 1 reproduced on 2 ranks by scripts/paper/table1.py
with the model parameters settled for all rows (h = 1.5 dx, d0 = 10, no
filter; docs/log/table1.md).  The row C_rough = 0.006, q = 1 (paper H = 0.447 m,
n = 0.0261) is the cheapest.  What it checks is n within 8 % of the
paper's (H_sim is computed from n, so "H within 5 %" is the same check, at
0.6 times the error).  The row is one of those h was settled on (a fit, not
a validation: docs/log/table1.md); with h = 1.2 dx the same reach gave n 16 %
low, so the test tells the two settings apart.  About a minute on 2 cores."""
import csv

import pytest

from mpisph import design
from mpisph import reference as ref
from mpisph.paper_reach import pick, protocol, summarise
from conftest import ROOT, mpirun, script


def test_row_0006_q1_n_within_8_percent_of_the_papers(tmp_path):
    assert design.H_OVER_DX == 1.5                     # the setting this row was settled with
    out = tmp_path / "t1"
    r = mpirun(2, [ROOT / "scripts" / "paper" / "table1.py", "--rows", "0.006:1", "--length", "8", "--out", out,
                   "--csv", tmp_path / "t1.csv"], timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    with open(tmp_path / "t1.csv") as fh:
        (row,) = list(csv.DictReader(fh))
    assert not row["error"], row["error"]              # the analysis found the reach steady
    paper = ref.paper_row(1, 0.006, 1)
    assert float(row["H_paper"]) == paper["depth_m"]
    # measured (2026-12-16): H_sim 0.4386 m against 0.447 (-1.9 %), n 0.02532 against 0.0261
    assert abs(float(row["H_err"])) <= 0.05
    assert float(row["n_sim"]) == pytest.approx(paper["manning_n"], rel=0.08)
    # scripts/paper/band_split.py on the same reach: the band holds the 1.67-1.79 rows
    # of every Table 1 row (docs/log/table1.md, a regression figure; the split's three
    # parts add up to the n error by construction, so their sum is not checked)
    s = script("band_split").reach(out / "row_0.006_1", last=3)
    assert 1.55 <= s["k_b"] <= 1.9


def test_summary_puts_n_error_first_and_counts_a_within_30_percent():
    """scripts/paper/table1.py's summary line (mpisph.paper_reach.summarise), on three made-up rows worked by hand:
    |n error| 0.01, 0.03, 0.08 (median 3.0 %, worst 8.0 %), a/v* over the
    paper's 1.2, 2.0, 0.5 (median 1.20, one within 30 %); a failed row is
    counted in the rows but not in the medians."""
    rows = [dict(n_err=0.01, H_err=0.006, a_over_u_star=1.2, a_over_u_star_paper=1.0),
            dict(n_err=-0.03, H_err=-0.018, a_over_u_star=1.0, a_over_u_star_paper=0.5),
            dict(n_err=0.08, H_err=0.048, a_over_u_star=0.25, a_over_u_star_paper=0.5),
            dict(error="not steady")]
    assert summarise(rows) == ("4 rows, median |n error| 3.0 %, worst 8.0 %; median |H error| 1.8 %, worst 4.8 %; "
                                  "a/v* over the paper's: median 1.20, range 0.50-2.00, 1 of 3 within 30 %")
    assert summarise([dict(error="x")]) == "1 rows, none analysed"


def test_the_reach_defaults_are_the_tables_protocol():
    """Without --length / --relaxations a row runs as docs/log/table1.md's table
    (mpisph.paper_reach.protocol)
    did: 8 m reaches for q <= 2 and 4 m above, 4 relaxation times, 3 from
    q = 20 (a 2 m reach of row 0.006:1 gives n 3 % higher than its 8 m
    reach: docs/log/table1.md, "One reach per row")."""
    assert protocol(1.0) == (8.0, 4.0) and protocol(2.0) == (8.0, 4.0)
    assert protocol(5.0) == (4.0, 4.0) and protocol(10.0) == (4.0, 4.0)
    assert protocol(20.0) == (4.0, 3.0) and protocol(40.0) == (4.0, 3.0)
    assert protocol(2.0, 2.0, 6.0) == (2.0, 6.0)


def test_a_bad_row_key_is_named():
    """mpisph.paper_reach.pick names the key that is malformed or has no row
    (scripts/paper/table1.py and reach_from_run.py turn it into an error exit)."""
    assert pick(["0.004:5"], 1)[0]["depth_m"] == pytest.approx(0.999)
    with pytest.raises(ValueError, match="'0.004:x': expected"):
        pick(["0.004:x"], 1)
    with pytest.raises(ValueError, match="no row '0.123:5'"):
        pick(["0.123:5"], 1)
    with pytest.raises(ValueError, match="expected alpha"):
        pick(["0.004:5"], 2)
