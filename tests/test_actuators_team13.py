"""kind = "team13": a coarse TEAM 13 run end to end through the actuator runner, and bad
configs refused in one line with nothing written."""

import csv
import json
from pathlib import Path

import pytest

from pipeline.stages.actuators import run

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "team13.toml"


def _coarse(tmp_path: Path, edits: dict | None = None) -> Path:
    """configs/team13.toml with a coarse mesh (plus ``edits``: line prefix -> line)."""
    edits = {"h_gap_mm =": "h_gap_mm = 1.5", "h_steel_mm =": "h_steel_mm = 3.2",
             "h_far_mm =": "h_far_mm = 60.0", **(edits or {})}
    lines, todo = [], dict(edits)
    for ln in CONFIG.read_text().splitlines():
        for k in list(todo):
            if ln.startswith(k):
                ln = todo.pop(k)
        lines.append(ln)
    out = tmp_path / "team13.toml"
    out.write_text("\n".join(lines) + "\n")
    return out


@pytest.mark.slow
def test_team13_coarse_run(tmp_path):
    """The config path and the files, on the coarse mesh with P1 elements (P2 on that mesh
    is tests/test_fem_team13.py's; that the config's order reaches the solve is the next
    test's)."""
    out = tmp_path / "out"
    rec = run(_coarse(tmp_path, {"order =": "order = 1"}), out)
    with open(out / "flux.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["position", "part", "z_mm", "x_mm", "ampere_turns", "B_T",
                             "measured_G052_T", "measured_G047_T", "error_pct"]
    assert len(rows) == 50  # 25 sections x 2 excitations
    at1 = [r for r in rows if float(r["ampere_turns"]) == 1000]
    at3 = [r for r in rows if float(r["ampere_turns"]) == 3000]
    assert all(r["error_pct"] != "" for r in at1) and all(r["error_pct"] == "" for r in at3)
    for r in at1:  # the project's rule against the specimens' mean
        m = 0.5 * (float(r["measured_G052_T"]) + float(r["measured_G047_T"]))
        assert float(r["error_pct"]) == pytest.approx(100 * (m - float(r["B_T"])) / m, abs=1e-3)
    assert all((r["x_mm"] == "") == (r["part"] != "flange") for r in rows)
    with open(out / "air_line.csv") as fh:
        air = list(csv.DictReader(fh))
    assert len(air) == 22 and sum(r["measured_T"] != "" for r in air) == 11
    with open(out / "points.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 8
    assert (out / "flux.png").stat().st_size > 1000
    run_json = json.loads((out / "run.json").read_text())
    assert run_json["errors"]["1000.0"]["sections"] == 23
    assert rec["image_channel_max_diff_pct"]
    assert run_json["order"] == 1 and run_json["unknowns"] == run_json["nodes"]


def test_the_configs_mesh_coil_and_newton_keys_reach_the_fe(tmp_path, monkeypatch):
    """Every key of [mesh] and [coil], the excitations and newton_rtol are what the mesher and
    the solve receive (the shipped P2 among them), without meshing or solving."""
    from fem.benchmarks import team13 as bench

    seen = {}

    class Stop(Exception):
        pass

    def mesh(**kw):
        seen["mesh"] = kw
        return "the mesh"

    def solve(tm, sections, ampere_turns, steel, **kw):
        seen["solve"] = (tm, len(sections), tuple(ampere_turns), kw)
        raise Stop

    monkeypatch.setattr(bench, "team13_mesh", mesh)
    monkeypatch.setattr(bench, "team13_solve", solve)
    cfg = _coarse(tmp_path, {"layers =": "layers = 8", "corner_segments =": "corner_segments = 5",
                             "newton_rtol =": "newton_rtol = 1e-7", "seed =": "seed = 3",
                             "gap_margin_mm =": "gap_margin_mm = 1.5"})
    with pytest.raises(Stop):
        run(cfg, tmp_path / "out")
    m = seen["mesh"]
    assert (m["h_gap"], m["h_steel"], m["h_far"], m["gap_margin"], m["seed"]) == pytest.approx(
        (1.5e-3, 3.2e-3, 60e-3, 1.5e-3, 3), rel=1e-12)
    tm, n_sections, ats, kw = seen["solve"]
    assert tm == "the mesh" and n_sections == 25 and ats == (1000.0, 3000.0)
    assert kw["order"] == 2 and kw["layers"] == 8 and kw["corner_segments"] == 5
    assert kw["rtol"] == 1e-7 and list(kw["air_x_mm"]) == [10.0 * k for k in range(1, 12)]
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize(
    ("edits", "match"),
    [
        ({"ampere_turns =": "ampere_turns = [0]"}, "ampere_turns"),
        ({"gap_mm =": "gap_mm = 0.0"}, "gap"),
        ({"newton_rtol =": "newton_rtol = 1e-8\nspeed = 3"}, "speed"),
        ({"bh_curve =": 'bh_curve = "nowhere.csv"'}, "bh_curve"),
        ({"h_gap_mm =": "h_gap_mm = 5.0"}, "h_gap <= h_steel"),
        ({"channel_y_mm =": "channel_y_mm = [30.0, 65.0]"}, "channel_y"),
        ({"order =": "order = 3"}, "mesh.order = 3: must be >= 1 and <= 2"),
        ({"seed =": "seed = 1\nh_steel_gap_mm = 5.0"}, "h_gap <= h_steel_gap <= h_steel"),
        ({"seed =": "seed = 1\nh_steel_gap_mm = -1.0"}, "h_steel_gap"),
    ],
)
def test_bad_team13_configs(tmp_path, edits, match):
    with pytest.raises(ValueError, match=match):
        run(_coarse(tmp_path, edits), tmp_path / "out")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
