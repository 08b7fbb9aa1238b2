"""TEAM 13's worst sections (docs/fem-verification.md, "The worst sections, checked" and
"Local refinement at P2"): every figure those paragraphs quote is recomputed here from the
shipped study files, so the prose cannot drift from the data."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from fem.benchmarks.team13_data import read_measured

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"
DEFAULT = dict(h_gap_mm="0.35", h_steel_mm="2.24", h_steel_gap_mm="2.24", gap_margin_mm="1.0",
               h_far_mm="28.0", order="2")


def _csv(name):
    with open(DATA / name) as fh:
        return list(csv.DictReader(fh))


def _minus(v: float, fmt: str) -> str:
    return format(v, fmt).replace("-", "−")


@pytest.fixture(scope="module")
def doc():
    return " ".join((ROOT / "docs" / "fem-verification.md").read_text().split())  # unwrapped


@pytest.fixture(scope="module")
def default():
    rows = [r for r in _csv("team13_mesh_study_sections.csv")
            if all(r[k] == v for k, v in DEFAULT.items())]
    assert len(rows) == 25
    return {int(r["position"]): r for r in rows}


def test_worst_sections_as_documented(doc, default):
    meas = {r["position"]: r for r in read_measured()}
    mean = {k: 0.5 * (r["measured_G052_T"] + r["measured_G047_T"]) for k, r in meas.items()}
    B = {k: float(r["B_T"]) for k, r in default.items()}
    Bp = {k: float(r["B_plane_T"]) for k, r in default.items()}
    err = {k: float(r["error_pct"]) for k, r in default.items()}
    kept = [k for k in B if k not in (7, 8)]
    worst = sorted(kept, key=lambda k: -abs(err[k]))[:3]
    assert worst == [9, 6, 10]
    for k in worst:
        assert f"(position {k}, {_minus(err[k], '.2f')} %)" in doc
        assert f"{B[k]:.4f}/{Bp[k]:.4f}" in doc
        spread = abs(meas[k]["measured_G052_T"] - meas[k]["measured_G047_T"]) / mean[k] * 100
        assert f"{spread:.1f}" in doc
        assert f"{100 * spread / abs(err[k]):.0f} %" in doc  # the spread against the error
    # the wider gap reads the larger flux at 9 and 6 only
    assert [k for k in kept if meas[k]["measured_G052_T"] > meas[k]["measured_G047_T"]] == [6, 9]
    dev = {k: abs(Bp[k] / B[k] - 1) * 100 for k in kept}
    assert f"agree to {max(v for k, v in dev.items() if k not in (18, 19)):.1f} %" in doc
    assert f"({max(dev[18], dev[19]):.1f} %)" in doc
    # the station's sensitivity: the FE's secant slope between the neighbouring stations,
    # and the shift that would explain the surplus (3-5 mm)
    slope9 = (B[10] - B[8]) / (20.0 - 2.1)
    slope6 = (B[7] - B[5]) / (60.0 - 40.0)
    slope10 = (B[11] - B[9]) / (30.0 - 10.0)
    assert f"by {slope9:.3f} T/mm along" in doc and f"by {abs(slope6):.3f} T/mm up" in doc
    for k, sl in ((9, slope9), (6, slope6), (10, slope10)):
        assert 2.5 <= abs((B[k] - mean[k]) / sl) <= 5.0
    for k in (1, 5, 6, 9, 17):
        assert f"+{B[k] - mean[k]:.3f} T" in doc
    assert f"gains {B[17] - B[9]:.3f} T" in doc and f"{mean[17] - mean[9]:.3f} T measured" in doc
    assert all(abs(B[k] - mean[k] - 0.01) < 0.003 for k in range(19, 26))  # "about +0.01 T"
    spread = [abs(meas[k]["measured_G052_T"] - meas[k]["measured_G047_T"]) / mean[k] * 100
              for k in kept]
    assert max(spread) < 2.0  # "moves no measured section by more than 2 %"


def test_worst_to_mean_ratio_and_position_9_as_documented(doc):
    p2 = [r for r in _csv("team13_mesh_study.csv") if r["order"] == "2"]
    ratio = [float(r["worst_abs_error_pct"]) / float(r["mean_abs_error_pct"]) for r in p2]
    assert f"is {min(ratio):.1f}–{max(ratio):.1f} times the mean |error|" in doc
    local = [r for r in p2 if r["worst_position"]]
    assert len(local) >= 5 and all(r["worst_position"] == "9" for r in local)
    e9 = [abs(float(r["error_pct"])) for r in _csv("team13_mesh_study_sections.csv")
          if r["position"] == "9" and r["order"] == "2"]
    assert f"between {min(e9):.2f} and {max(e9):.2f} %" in doc


def test_local_refinement_figures_as_documented(doc):
    """The ratios the local-refinement paragraph quotes, from the study's rows."""
    rows = {(r["h_steel_gap_mm"], r["gap_margin_mm"]): r for r in _csv("team13_mesh_study.csv")
            if r["order"] == "2" and r["h_gap_mm"] == "0.35"}
    d, m3, s112 = rows[("2.24", "1.0")], rows[("2.24", "3.0")], rows[("1.12", "1.0")]

    def f(r, k):
        return float(r[k])

    assert f"gains {f(d, 'mean_abs_error_pct') - f(m3, 'mean_abs_error_pct'):.2f} points" in doc
    assert f"and {f(d, 'worst_abs_error_pct') - f(m3, 'worst_abs_error_pct'):.1f} of worst" in doc
    assert round(f(m3, "dofs") / f(d, "dofs")) == 2  # "twice the unknowns"
    assert f"{f(m3, 'cpu_s') / f(d, 'cpu_s'):.1f} times the CPU" in doc
    assert round(3 * (f(s112, "dofs") / f(d, "dofs") - 1)) == 1  # "a third more unknowns"
    assert abs(f(s112, "cpu_s") - f(d, "cpu_s")) < 2  # "at the same CPU"
    sec = [r for r in _csv("team13_mesh_study_sections.csv") if r["position"] == "1"]
    e1 = {(r["h_steel_gap_mm"], r["gap_margin_mm"]): abs(float(r["error_pct"])) for r in sec}
    assert f"goes from {e1[('2.24', '1.0')]:.2f} to {min(e1.values()):.2f} %" in doc
    means = [f(r, "mean_abs_error_pct") for r in rows.values() if r["worst_position"]]
    assert f"mean moves by {max(means) - min(means):.2f} points" in doc
