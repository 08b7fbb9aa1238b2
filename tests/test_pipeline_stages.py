"""Stage stamps: a config edit touches exactly the stamps of the stages it affects."""

import os

from pipeline import paths
from pipeline.config import build_config, load_toml
from pipeline.stages import write_targets


def stamp_times(folder):
    return {p.name: p.stat().st_mtime_ns for p in folder.glob("*.json")}


def test_stamps_change_only_where_inputs_change(tmp_path):
    raw = load_toml(paths.DEFAULT_CONFIG)
    out = tmp_path / "build" / "targets.mk"
    changed = write_targets(build_config(raw), paths.DEFAULT_CONFIG, out)
    assert "fem-d0.38" in changed and "model" in changed
    mk = out.read_text()
    assert "CASES := d0.38 d0.51 d0.64" in mk
    # Age every stamp so a rewrite is visible in its mtime.
    for p in out.parent.glob("*.json"):
        os.utime(p, ns=(1, 1))
    before = stamp_times(out.parent)

    assert write_targets(build_config(raw), paths.DEFAULT_CONFIG, out) == []
    assert stamp_times(out.parent) == before

    # The coupled step's stamp covers every input (it reruns the FE and the model), so it
    # changes with each edit.
    raw["cases"][1]["insertion_force_mN"] = 16.0  # a needle-model input only
    assert write_targets(build_config(raw), paths.DEFAULT_CONFIG, out) == ["model", "couple"]

    raw["cases"][1]["arc_tip_deflection_mm"] = 20.0  # the FE geometry of one diameter
    assert write_targets(build_config(raw), paths.DEFAULT_CONFIG, out) == ["fem-d0.51", "couple"]
