"""The ``samples`` docs block (pipeline/report/samples.py): a study's samples.csv counted per
needle and side, the share on the magnet's side within conditions on the inputs that the
block's marker names, and the cost from timing.json; every number of it follows the file.

The fixtures are tiny synthetic study folders whose counts are worked out by hand here.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipeline.report.docs import find_blocks, update_docs

INPUTS = [{"name": "nu_T"}, {"name": "near_edge_x_mm"}]


def _study(folder: Path, header: str, rows: list[str], timing: dict | None = None) -> Path:
    folder.mkdir(parents=True)
    (folder / "study.json").write_text(json.dumps({"samples": len(rows), "inputs": INPUTS}))
    (folder / "samples.csv").write_text(header + "\n" + "\n".join(rows) + "\n")
    if timing is not None:
        (folder / "timing.json").write_text(json.dumps(timing))
    return folder


def _wire(folder: Path) -> Path:
    """Four samples of a wire-model study, one needle: tips +10, +20, +30 (bevel side) and
    −40 (magnet side, at nu_T = 0.49); one sample with a fit warning."""
    return _study(folder, "index,nu_T,near_edge_x_mm,fit_warnings_d0.38,tip_d0.38_mm",
                  ["0,0.42,5,0,10", "1,0.44,40,1,20", "2,0.49,5,0,-40", "3,0.485,40,0,30"],
                  {"computed": 4, "cached": 0, "mean_eval_cpu_seconds": 0.654,
                   "wall_seconds": 12.0, "workers": 2})


def _render(tmp_path: Path, marker: str) -> list[str]:
    doc = tmp_path / "r.md"
    doc.write_text(f"<!-- generated: {marker} -->\n<!-- end generated -->\n")
    update_docs([doc], tmp_path)
    assert update_docs([doc], tmp_path, check=True) == []  # written once, then stable
    return doc.read_text().splitlines()


def test_samples_block_counts_sides_medians_and_conditions(tmp_path):
    _wire(tmp_path / "results" / "studies" / "w")
    lines = _render(tmp_path, "samples results/studies/w nu_T<0.46 nu_T>=0.48")
    row = next(ln for ln in lines if ln.startswith("| 0.38 |"))
    # percentiles of (−40, 10, 20, 30): numpy's linear rule, p05 = −40 + 0.15 × 50 = −32.5
    assert row == ("| 0.38 | 4 | −32.5 / 15.0 / 28.5 | −40.0 – 30.0 | 3 (20.0) | 1 (−40.0) "
                   "| 1 |"), row
    assert "| all | 4 | 25 % (1/4) |" in lines
    assert "| `nu_T` < 0.46 | 2 | 0 % (0/2) |" in lines
    assert "| `nu_T` ≥ 0.48 | 2 | 50 % (1/2) |" in lines
    caption = lines[-2]
    assert "4 evaluations computed (0 from the cache), 0.65 CPU s each" in caption
    assert "12 s of wall time on 2 workers" in caption


def test_samples_block_of_the_coupled_model_counts_each_outcome(tmp_path):
    """Converged (one of them on the magnet's side), snapped, refused, not converged: only
    the converged tips enter the percentiles; the magnet's side is the negative tips and the
    snapped samples among those with an outcome (the refused and not converged left out)."""
    _study(tmp_path / "results" / "studies" / "c",
           "index,nu_T,near_edge_x_mm,outcome_d0.51,tip_d0.51_mm",
           ["0,0.47,5,converged,20", "1,0.47,5,converged,24", "2,0.49,5,converged,-30",
            "3,0.49,40,snapped,", "4,0.45,40,refused,", "5,0.45,40,not_converged,"])
    lines = _render(tmp_path, "samples results/studies/c near_edge_x_mm>30")
    row = next(ln for ln in lines if ln.startswith("| 0.51 |"))
    assert row == ("| 0.51 | 3 | −25.0 / 20.0 / 23.6 | −30.0 – 24.0 | 2 (22.0) | 1 (−30.0) "
                   "| 1 | 1 | 1 | — |"), row
    assert "| all | 6 | 50 % (2/4) |" in lines
    assert "| `near_edge_x_mm` > 30 | 3 | 100 % (1/1) |" in lines
    assert not any("Cost" in ln for ln in lines)  # no timing.json, no cost sentence


def test_samples_block_follows_the_file(tmp_path):
    """A changed sample changes the block: the docs then differ until make docs."""
    study = _wire(tmp_path / "results" / "studies" / "w")
    doc = tmp_path / "r.md"
    doc.write_text("<!-- generated: samples results/studies/w nu_T>=0.48 -->\n"
                   "<!-- end generated -->\n")
    update_docs([doc], tmp_path)
    csv = study / "samples.csv"
    csv.write_text(csv.read_text().replace("3,0.485,40,0,30", "3,0.485,40,0,-30"))
    assert any("differs" in s for s in update_docs([doc], tmp_path, check=True))
    update_docs([doc], tmp_path)
    assert "| `nu_T` ≥ 0.48 | 2 | 100 % (2/2) |" in doc.read_text()


@pytest.mark.parametrize("cond, match", [("nu_T=0.4", "must be <input><op><number>"),
                                         ("K_T<3", "'K_T' is not an input")])
def test_samples_block_refuses_a_bad_condition_and_writes_nothing(tmp_path, cond, match):
    _wire(tmp_path / "results" / "studies" / "w")
    doc = tmp_path / "r.md"
    text = f"<!-- generated: samples results/studies/w {cond} -->\nold\n<!-- end generated -->\n"
    doc.write_text(text)
    with pytest.raises(ValueError, match=match):
        update_docs([doc], tmp_path)
    assert doc.read_text() == text


def test_only_the_samples_block_takes_arguments():
    with pytest.raises(ValueError, match="takes no arguments"):
        find_blocks("<!-- generated: morris results/studies/s nu_T<0.4 -->\nx\n"
                    "<!-- end generated -->\n")
    (b,) = find_blocks("<!-- generated: samples results/studies/s nu_T<0.4 x>=2 -->\nx\n"
                       "<!-- end generated -->\n")
    assert (b["folder"], b["args"].split()) == ("results/studies/s", ["nu_T<0.4", "x>=2"])


def test_inputs_block_lists_the_study_inputs_as_study_json_holds_them(tmp_path):
    study = tmp_path / "results" / "studies" / "b"
    study.mkdir(parents=True)
    (study / "study.json").write_text(json.dumps({
        "study": "configs/studies/b.toml", "method": "bands", "model": "coupled",
        "samples": 50, "distinct": 50, "settings": {"samples": 50, "seed": 7},
        "inputs": [{"name": "nu_T", "range": [0.4, 0.495], "distribution": "normal",
                    "mean": 0.47, "sd": 0.02, "reason": "r"},
                   {"name": "chi0", "range": [50.0, 1000.0], "distribution": "loguniform",
                    "mean": None, "sd": None, "reason": "r"},
                   {"name": "near_edge_x_mm", "range": [-30.8, 50.0],
                    "distribution": "uniform", "mean": None, "sd": None, "reason": "r"}]}))
    lines = _render(tmp_path, "inputs results/studies/b")
    assert [ln for ln in lines if ln.startswith("| `")] == [
        "| `nu_T` | normal (0.47 ± 0.02), truncated to the range | 0.4 … 0.495 |",
        "| `chi0` | log-uniform | 50 … 1000 |",
        "| `near_edge_x_mm` | uniform | −30.8 … 50 |"]
    assert "50 samples, 50 distinct evaluations, seed 7;" in lines[-2]
