"""A config may name the gel's indentation record instead of E_T: the record gives the
CLI's E_T, bad records and both-or-neither are one-line errors naming the field, and the
record is part of the build (make lists it, the model's stamp hashes it)."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from pipeline.config import paths
from pipeline.config.schema import ConfigError, build_config, load_config, load_toml
from pipeline.stages.provenance import write_targets

RECORD = paths.ROOT / "tissue" / "data" / "indentation_synthetic.csv"
CONFIG = paths.CONFIGS / "paper_elastic_record.toml"


def _raw(record=None, **tissue):
    raw = load_toml(CONFIG)
    if record is not None:
        raw["tissue"]["youngs_modulus_record"] = str(record)
    raw["tissue"].update(tissue)
    return raw


def _one_line_error(raw, *fields):
    with pytest.raises(ConfigError) as err:
        build_config(raw)
    msg = str(err.value)
    assert "\n" not in msg
    for f in fields:
        assert f in msg, msg
    return msg


def test_the_record_gives_the_same_E_T_as_the_cli(tmp_path, monkeypatch):
    import tissue
    from pipeline.cli.main import main

    full = tissue.modulus_from_record  # the CLI's bootstrap, shortened: E does not use it
    monkeypatch.setattr(tissue, "modulus_from_record", lambda *a, **k: full(*a, n_boot=20, **k))

    out = tmp_path / "E.json"
    assert main(["tissue", "modulus", str(RECORD), "--poisson", "0.49", "--out", str(out)]) == 0
    cli = json.loads(out.read_text())["E_kPa"] * 1e3
    cfg = load_config(CONFIG)
    assert cfg.tissue.poisson_ratio == 0.49 and cfg.tissue.foundation == "elastic"
    assert cfg.tissue.youngs_modulus == pytest.approx(cli, rel=1e-12)
    assert cfg.tissue.youngs_modulus == pytest.approx(25.6e3, rel=2e-3)  # the synthetic truth
    # read with the config's own nu: E = (1 - nu^2) E_r
    other = build_config(_raw(poisson_ratio=0.45)).tissue.youngs_modulus
    assert other / cfg.tissue.youngs_modulus == pytest.approx((1 - 0.45**2) / (1 - 0.49**2))


def test_both_fields_and_neither_are_one_line_errors():
    _one_line_error(_raw(youngs_modulus_kPa=25.6), "tissue.youngs_modulus_kPa",
                    "tissue.youngs_modulus_record", "not both")
    raw = _raw()
    for key in ("youngs_modulus_record", "indenter_diameter_mm"):
        del raw["tissue"][key]
    _one_line_error(raw, "tissue.youngs_modulus_kPa", "tissue.youngs_modulus_record")
    raw = load_toml(paths.CONFIGS / "paper_elastic.toml")
    raw["tissue"]["indenter_diameter_mm"] = 10.0  # no record to go with it
    _one_line_error(raw, "tissue.indenter_diameter_mm", "tissue.youngs_modulus_record")


def test_a_missing_record_is_a_one_line_error(tmp_path):
    _one_line_error(_raw(tmp_path / "gone.csv"), "tissue.youngs_modulus_record", "not found")


@pytest.mark.parametrize("what", ["bh_curve", "loading_only", "metres", "numbers"])
def test_a_record_that_is_not_an_indentation_curve_is_refused(tmp_path, what):
    bad = tmp_path / "bad.csv"
    if what == "bh_curve":  # another CSV the project ships
        shutil.copy(paths.ROOT / "fem" / "data" / "bh_music_wire.csv", bad)
    elif what == "numbers":
        bad.write_text("depth_mm,force_N\n1,a\n")
    else:
        h = np.linspace(0.0, 4.0, 200)
        P = 0.5 * np.clip(h - 0.3, 0, None) ** 1.5
        if what == "metres":  # a load-unload curve, but its depth column in metres
            h, P = np.r_[h, h[::-1]] * 1e-3, np.r_[P, 0.9 * P[::-1]]
        bad.write_text("depth_mm,force_N\n" + "".join(f"{a:.6g},{b:.6g}\n"
                                                      for a, b in zip(h, P, strict=True)))
    msg = _one_line_error(_raw(bad), "tissue.youngs_modulus_record", "not an indentation curve")
    assert str(bad) in msg


@pytest.mark.parametrize(("key", "value", "text"), [
    ("poisson_ratio", 0.5, "tissue.poisson_ratio = 0.5"),
    ("poisson_ratio", 0.7, "tissue.poisson_ratio = 0.7"),
    ("youngs_modulus_kPa", 0.0, "tissue.youngs_modulus_kPa = 0"),
    ("youngs_modulus_kPa", -25.6, "tissue.youngs_modulus_kPa = -25.6"),
])
def test_the_elastic_laws_bad_inputs_are_one_line_errors(key, value, text):
    raw = load_toml(paths.CONFIGS / "paper_elastic.toml")
    raw["tissue"][key] = value
    _one_line_error(raw, text)
    if key == "poisson_ratio":  # with a record too (it is read with nu_T)
        _one_line_error(_raw(poisson_ratio=value), text)


def test_the_record_is_a_named_file_of_the_build(tmp_path):
    record = tmp_path / "ind.csv"
    shutil.copy(RECORD, record)
    raw = _raw(record)
    out, results = tmp_path / "build" / "targets.mk", tmp_path / "results"

    def run():
        changed = write_targets(build_config(raw), CONFIG, out, results)
        for p in out.parent.glob("*.json"):
            os.utime(p, ns=(1, 1))
        return changed

    assert "model" in run()
    mk = out.read_text()
    files = next(ln for ln in mk.splitlines() if ln.startswith("USER_FILES := "))
    assert str(record) in files.split()
    assert f"{out}: $(USER_FILES)" in mk and "$(USER_FILES): ;" in mk
    assert run() == []
    record.write_text(record.read_text() + "\n")  # same E_T, other bytes: still an edit
    assert run() == ["model"]  # what reads E_T, nothing else
    head, *rows = record.read_text().split()
    record.write_text(head + "\n" + "".join(f"{r.split(',')[0]},{float(r.split(',')[1]) * 1.01}\n"
                                           for r in rows))
    assert run() == ["model"]  # 1 % more force: E_T 1 % higher
    assert build_config(raw).tissue.youngs_modulus == pytest.approx(
        1.01 * load_config(CONFIG).tissue.youngs_modulus, rel=1e-3)
    record.unlink()
    with pytest.raises(ConfigError, match=r"^tissue\.youngs_modulus_record: .*not found$"):
        run()


def test_a_study_that_samples_nu_T_rereads_the_records_E_T():
    from pipeline.studies.needle_models import needle_options

    cfg = load_config(CONFIG)
    tissue, _ = needle_options(cfg, {"nu_T": 0.45})
    assert tissue.youngs_modulus == pytest.approx(
        build_config(_raw(poisson_ratio=0.45)).tissue.youngs_modulus, rel=1e-12)
    tissue, _ = needle_options(cfg, {"nu_T": 0.45, "E_T_kPa": 25.0})
    assert tissue.youngs_modulus == 25.0e3


@pytest.mark.parametrize(("name", "rng", "text"), [
    ("nu_T", [0.45, 0.5], r"\(nu_T\)\.range = \[0\.45, 0\.5\]: must lie inside \(-1, 0\.5\)"),
    ("E_T_kPa", [-1.0, 26.2], r"\(E_T_kPa\)\.range = \[-1, 26\.2\]: must lie inside \(0, inf\)"),
])
def test_an_elastic_study_refuses_nu_T_at_one_half_and_E_T_at_zero(name, rng, text):
    from pipeline.studies.spec import parse_study

    path = paths.CONFIGS / "studies" / "sensitivity_elastic.toml"
    raw = load_toml(path)
    next(i for i in raw["inputs"] if i["name"] == name)["range"] = rng
    with pytest.raises(ConfigError, match=text) as err:
        parse_study(raw, path)
    assert "\n" not in str(err.value)
