"""The shipped test data cannot go stale: tests/data/paper/ holds the point loads the
default config's FE wrote (results/loads/d*.csv) and the fits.json the pipeline made of
them. Refitting the loads with the shipped code must give that fits.json, and its
provenance must be the default config's loads inputs; regenerate both with
``make test-data`` (after ``make``) when either changes."""

from __future__ import annotations

import json

from pipeline.config import paths
from pipeline.config.schema import load_config
from pipeline.loads.provenance import check_provenance
from pipeline.stages.loads import run_fits

DATA = paths.ROOT / "tests" / "data" / "paper"


def test_the_shipped_fits_are_what_the_shipped_code_makes_of_the_shipped_loads(tmp_path):
    cfg = load_config(paths.DEFAULT_CONFIG)
    loads = [DATA / f"{paths.diameter_tag(c.diameter)}.csv" for c in cfg.cases]
    out = tmp_path / "fits.json"
    run_fits(cfg, loads, out)
    assert json.loads(out.read_text()) == json.loads((DATA / "fits.json").read_text())


def test_the_shipped_fits_are_the_default_configs():
    cfg = load_config(paths.DEFAULT_CONFIG)
    check_provenance(json.loads((DATA / "fits.json").read_text()), cfg, DATA / "fits.json")
