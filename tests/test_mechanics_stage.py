"""The mechanics tip through the pipeline's model stage, with a hand-built tip law in place
of the gel's (tissue.cutting is another package's work): the files, P as an output, the
mechanisms' table and the refusals."""

from __future__ import annotations

import dataclasses
import functools
import math
import sys

import pytest

import needle
import pipeline.model.tip as tipmod
from needle.rod import rod_deflection
from pipeline.config import paths
from pipeline.config.schema import ConfigError, build_config, load_toml
from pipeline.model.setup import resolve
from pipeline.report.cells import read_csv
from pipeline.report.docs import render_block
from pipeline.stages.model import write_model_outputs

FITS = paths.ROOT / "tests" / "data" / "paper" / "fits.json"


def _raw(**model):
    raw = load_toml(paths.CONFIGS / "paper.toml")
    raw["name"] = "mech_test"
    raw.pop("fig10")
    for case, bevel in zip(raw["cases"], (29.25, 32.73, 32.04), strict=True):
        case["bevel_angle_deg"] = bevel
    raw["tissue"]["friction_coefficient"] = 0.2
    raw["model"].update({"tip": "mechanics", "n_elements": 8, "increment_mm": 5.0,
                         "axial_tissue": "none", **model})
    return raw


@pytest.fixture
def law(monkeypatch):
    """θ_0 grows with the bevel angle, dθ/dQ and F_b fixed: numbers made up for the test."""
    calls = []

    def fake(d, bevel, E, nu, gc, mu):
        calls.append((d, bevel, mu))
        return needle.TipLaw(gc * d, 0.01, 0.02 * bevel, 0.5)

    monkeypatch.setattr(tipmod, "_gel_law", fake)
    return calls


@pytest.fixture
def coarse_rod(monkeypatch):
    """The stage's Kirchhoff rod (the large-deflection rows) on 201 nodes instead of 801:
    its dense Newton solves were most of these tests' time. The stage tests check the rows,
    not the rod's accuracy (tests/test_needle_tip.py checks it against the elastica on 801
    nodes; test_the_large_deflection_row_is_the_rod_under_the_beams_loads runs it as
    shipped)."""
    monkeypatch.setattr(tipmod, "rod_deflection", functools.partial(rod_deflection, nodes=201))


@pytest.mark.slow  # the whole mechanics stage: every mechanism, three needles (8 s)
def test_mechanics_stage_writes_table1_and_the_mechanisms(tmp_path, law, coarse_rod):
    cfg = build_config(_raw(contact="unilateral", shaft_compression=True))
    write_model_outputs(resolve(cfg), tmp_path, FITS)
    table = read_csv(tmp_path / "table1.csv")
    assert len(table) == 3
    # P is an output: the cutting force G_c·d plus the slit's friction over 150 mm
    for row, case in zip(table, cfg.cases, strict=True):
        f = needle.shaft_friction(case.diameter, cfg.tissue)
        p = 143.4 * case.diameter + f * 0.15
        assert float(row["insertion_force_mN"]) == pytest.approx(p * 1e3, rel=1e-5)
        assert float(row["passive_model_mm"]) > 0
        assert row["active_model_mm"] != ""
    mech = read_csv(tmp_path / "mechanisms.csv")
    names = {r["mechanism"] for r in mech}
    assert names == {"cut_angle", "tip_law", "large_deflection", "p_from_cutting",
                     "unilateral", "all", "all_mu0", "all_mu0.35"}
    assert {r["calibrated"] for r in mech} == {"True", "False"}
    cal = [r for r in mech if r["mechanism"] == "tip_law" and r["calibrated"] == "True"]
    for r, case in zip(cal, cfg.cases, strict=True):  # θ_0 fitted on the passive experiment
        assert float(r["passive_model_mm"]) == pytest.approx(case.passive_exp * 1e3, rel=1e-6)
    assert (tmp_path / "table1_calibrated.csv").exists()
    assert {m for _d, _b, m in law} == {0.2, 0.0, 0.35}
    # the law per needle and friction, from the config's bevel angles: make docs renders it
    laws = read_csv(tmp_path / "tip_laws.csv")
    assert [float(r[k]) for r in laws[:3] for k in ("diameter_mm", "bevel_deg", "friction")
            ] == pytest.approx([0.38, 29.25, 0.0, 0.38, 29.25, 0.2, 0.38, 29.25, 0.35],
                               rel=1e-12)
    assert float(laws[4]["kink_angle_deg"]) == pytest.approx(math.degrees(0.02 * math.radians(
        32.73)), rel=1e-9)
    (tmp_path / "provenance.json").write_text("{}")
    body = render_block("tip_laws", tmp_path, "results/mech_test")
    assert body.count("\n| 0.51 | 32.73 |") == 3 and "tip_laws.csv" in body


def test_the_cut_angle_default_ignores_the_mechanics_keys():
    raw = _raw()
    raw["model"].pop("tip")
    with pytest.raises(ConfigError, match=r"cases\[0\].bevel_angle_deg: only used with"):
        build_config(raw)
    raw = _raw()
    raw["cases"][1].pop("bevel_angle_deg")
    with pytest.raises(ConfigError, match=r"cases\[1\].bevel_angle_deg: required with"):
        build_config(raw)


def test_without_the_gel_law_the_mechanics_tip_is_a_one_line_error(tmp_path, monkeypatch):
    cfg = build_config(_raw())
    monkeypatch.setitem(sys.modules, "tissue.cutting", None)  # as a tree without it
    tipmod._gel_law.cache_clear()
    with pytest.raises(ValueError, match="needs tissue.cutting.tip_law"):
        write_model_outputs(resolve(cfg), tmp_path, None)
    assert not list(tmp_path.iterdir())


def test_the_large_deflection_row_is_the_rod_under_the_beams_loads(law):
    """At small slopes the rod under the final beam's loads gives the beam's tip back."""
    cfg = build_config(_raw())
    case = cfg.cases[2]
    small = needle.TipLaw(0.05, 0.0, 2e-3, 0.0)
    opts = dataclasses.replace(cfg.model, n_elements=16, increment=1e-3)
    setup = resolve(cfg)
    beam = tipmod.mechanics_run(setup, opts, case, small)[1]
    rod = tipmod.mechanics_run(setup, opts, case, small, rod=True)[1]
    assert rod == pytest.approx(beam, rel=2e-3)


def test_the_report_shows_the_mechanisms_as_the_files_hold_them(tmp_path):
    from pipeline.report.collect import collect_run
    from pipeline.report.render import write_report

    (tmp_path / "mechanisms.csv").write_text(
        "mechanism,diameter_mm,passive_model_mm,active_model_mm,calibrated\n"
        "cut_angle,0.38,40.1,39.0,False\ncut_angle,0.51,30.2,29.9,False\n"
        "tip_law,0.38,12.5,,False\ntip_law,0.51,11.25,10.5,False\n"
        "cut_angle,0.38,36.0,35.2,True\n")
    (tmp_path / "boundary_check.csv").write_text(
        "model,face,boundary_mm,passive_model_mm,passive_exp_mm\n"
        "cut_angle_calibrated,fixed,14.0,26.1,28.2\n")
    doc = collect_run(tmp_path)
    rows = doc["mechanisms"]["rows"]
    assert [(r["label"], r["calibrated"]) for r in rows] == [
        ("cut_angle", False), ("tip_law", False), ("cut_angle", True)]
    assert rows[1]["cells"][1]["passive"]["src"] == "mechanisms.csv#4/passive_model_mm"
    assert rows[2]["cells"][1]["passive"]["raw"] is None  # 0.51 mm not in the file
    write_report(doc, tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert "| tip law | no | 12.50 / — | 11.25 / 10.50 |" in md
    assert "| cut angle calibrated | fixed | 14.00 | 26.10 | 28.20 |" in md
    assert 'data-src="mechanisms.csv#4/passive_model_mm"' in (tmp_path / "report.html").read_text()


def test_the_coupled_loop_runs_the_mechanics_tip(law):
    """[coupling] mode = "self_consistent" with tip = "mechanics": the loop takes the tip
    law's insertions (its passive start is the mechanics needle's), and converges."""
    from test_coupling import Fixed, _cfg

    from pipeline.coupling import loop as coupling

    cfg = _cfg()
    cfg = dataclasses.replace(
        cfg, cases=tuple(dataclasses.replace(c, bevel_angle=math.radians(30.0))
                         for c in cfg.cases),
        tissue=dataclasses.replace(cfg.tissue, friction_coefficient=0.2),
        model=dataclasses.replace(cfg.model, tip="mechanics", axial_tissue="none"))
    res = coupling.run_coupled(resolve(cfg), Fixed())[0]
    case = cfg.cases[0]
    ref = needle.simulate_mechanics(case.diameter, cfg.tissue, cfg.model,
                                    tipmod.case_tip_law(cfg, case))
    assert res.passive.tip_deflection[-1] == ref.tip_deflection[-1]
    assert res.status == "converged"
    assert res.tip_deflection != ref.tip_deflection[-1]  # the loads moved it


def test_an_unstable_tip_law_is_reported_as_blanks_with_warnings(tmp_path, monkeypatch,
                                                                coarse_rod):
    """The gel's law may have no stable path (dθ/dQ < 0 against the tip's stiffness): the
    stage still writes its files, the tip law's cells blank and the reason in the warnings;
    the cut-angle rows are numbers."""
    monkeypatch.setattr(tipmod, "_gel_law",
                        lambda d, bevel, E, nu, gc, mu: needle.TipLaw(gc * d, -1e-3, -0.02, -9.0))
    cfg = build_config(_raw())
    write_model_outputs(resolve(cfg), tmp_path, FITS)
    table = read_csv(tmp_path / "table1.csv")
    assert table[0]["passive_model_mm"] == ""  # here the 0.38 mm needle has no stable path
    mech = read_csv(tmp_path / "mechanisms.csv")
    assert any(r["passive_model_mm"] == "" for r in mech if r["mechanism"] != "cut_angle")
    assert all(r["passive_model_mm"] != "" for r in mech if r["mechanism"] == "cut_angle")
    assert (tmp_path / "figures" / "fig9.png").is_file()
    warnings = (tmp_path / "model_warnings.json").read_text()
    assert "unstable path" in warnings


@pytest.mark.slow  # the mechanics stage with the point cut, calibrated too (8 s)
def test_a_cut_that_follows_the_point_runs_the_unstable_crack_law_and_fits_its_force(
        tmp_path, monkeypatch, coarse_rod):
    """cut = "point" with a law whose crack kink is unstable (as the gel's): every tip-law
    row is a number (the kink is not used); uncalibrated, the tip goes to the side F_b
    pushes it to (here away from the bevel side); calibrated, F_b per needle reaches its
    passive experiment."""
    monkeypatch.setattr(tipmod, "_gel_law",
                        lambda d, bevel, E, nu, gc, mu: needle.TipLaw(gc * d, -1e-3, -0.02, -9.0))
    cfg = build_config(_raw(cut="point"))
    write_model_outputs(resolve(cfg), tmp_path, FITS)
    mech = read_csv(tmp_path / "mechanisms.csv")
    rows = [r for r in mech if r["mechanism"] == "tip_law"]
    assert len(rows) == 6 and all(r["passive_model_mm"] != "" for r in rows)
    for r in rows:
        if r["calibrated"] == "False":
            assert float(r["passive_model_mm"]) < 0
        else:
            case = cfg.case(float(r["diameter_mm"]) * 1e-3)
            assert float(r["passive_model_mm"]) == pytest.approx(case.passive_exp * 1e3,
                                                                 rel=1e-6)
    assert "unstable path" not in (tmp_path / "model_warnings.json").read_text()
