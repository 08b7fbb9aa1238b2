"""The stage cache (issue 29 item 7; docs/pipeline.md, "The stage cache"): an FE stage's
outputs are computed once into build/cache/<stage>/<key>/, keyed by the content of its
inputs and code, and every config whose stage has those inputs copies them.

The make cases run on a copy of the repository with thin-wire variants of the smoke
config (no mesh, seconds), marked slow; the key and the entry's lock are unit-tested.
"""

from __future__ import annotations

import fcntl
import re
import shutil
import threading
import time
from pathlib import Path

import pytest
from repocopy import copy_tracked, make

from pipeline.stages import cache
from pipeline.stages.provenance import cache_keys

WIRE = 'extends = "smoke.toml"\nname = "{name}"\nremove = ["fem.vtu_depths_mm", "fig10"]\n' \
       '[fem]\nsolver = "wire"\n{fem}{extra}'
CONFIGS = {  # A and B share their FE inputs (B's gel differs); C changes one [fem] key
    "cache_a": WIRE.format(name="cache_a", fem="", extra=""),
    "cache_b": WIRE.format(name="cache_b", fem="",
                           extra="[tissue]\nstiffness_kN_per_m2 = 3.0\n"),
    "cache_c": WIRE.format(name="cache_c", fem="wire_segment_growth = 0.3\n", extra=""),
}


def steps(proc) -> list[str]:
    return re.findall(r"-m pipeline ([\w-]+)", proc.stdout)


def entries(repo: Path) -> set[str]:
    return {p.name for p in (repo / "build" / "cache" / "sweep").iterdir() if p.is_dir()}


@pytest.fixture(scope="module")
def repo(tmp_path_factory):
    if shutil.which("git") is None or shutil.which("flock") is None:
        pytest.skip("needs git and flock")
    dest = copy_tracked(tmp_path_factory.mktemp("cache-repo"))
    for name, text in CONFIGS.items():
        (dest / "configs" / f"{name}.toml").write_text(text)
    proc = make(dest, "CONFIG=configs/cache_a.toml")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "sweep" in steps(proc)
    return dest


@pytest.mark.slow
def test_two_configs_with_the_same_fe_inputs_share_an_entry(repo):
    before = entries(repo)
    assert len(before) == 1
    targets = make(repo, "CONFIG=configs/cache_b.toml", "build/cache_b/targets.mk")
    assert targets.returncode == 0, targets.stderr
    dry = make(repo, "-n", "CONFIG=configs/cache_b.toml")
    assert dry.returncode == 0 and "sweep" not in steps(dry)
    assert "pipeline.stages.cache copy" in dry.stdout
    proc = make(repo, "CONFIG=configs/cache_b.toml")
    assert proc.returncode == 0, proc.stderr
    assert steps(proc) == ["loads", "fits", "model", "figures", "provenance"]
    assert entries(repo) == before
    a, b = (repo / "results" / n / "forces" / "d0.38" for n in ("cache_a", "cache_b"))
    for f in ("L075.csv", "L150.csv", "manifest.json"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    tables = [(repo / "results" / n / "table1.csv").read_text() for n in ("cache_a", "cache_b")]
    assert tables[0] != tables[1]  # their gels differ: the model ran for each
    assert "Nothing to be done" in make(repo, "CONFIG=configs/cache_b.toml").stdout


@pytest.mark.slow
def test_changing_an_fe_key_makes_a_new_entry(repo):
    """Made up to the loads table, the first reader of the sweep's files: the steps after
    it (fits, model, figures, provenance) read no cache entry, and the chain through them
    is test_two_configs_with_the_same_fe_inputs_share_an_entry's."""
    loads = "results/cache_c/loads/d0.38.csv"
    before = entries(repo)
    proc = make(repo, "CONFIG=configs/cache_c.toml", loads)
    assert proc.returncode == 0, proc.stderr
    assert steps(proc) == ["targets", "sweep", "loads"]
    assert len(entries(repo) - before) == 1
    # and editing a config back to inputs an entry holds copies it, computing nothing
    cfg = repo / "configs" / "cache_c.toml"
    saved = cfg.read_text()
    cfg.write_text(saved.replace("wire_segment_growth = 0.3\n", ""))
    try:
        proc = make(repo, "CONFIG=configs/cache_c.toml", loads)
        assert proc.returncode == 0, proc.stderr
        assert "sweep" not in steps(proc) and "loads" in steps(proc)
        assert "pipeline.stages.cache copy" in proc.stdout
        a, c = (repo / "results" / n / "forces/d0.38/L150.csv" for n in ("cache_a", "cache_c"))
        assert a.read_bytes() == c.read_bytes()
    finally:
        cfg.write_text(saved)


# A deleted copy rebuilt from the cache (no sweep, its readers rerun, the same bytes, then
# nothing to do) is tests/test_faults.py::test_30_16_a_deleted_force_table_is_really_rebuilt:
# the same file deleted on the same thin-wire smoke chain, the same four checks.


def test_the_key_follows_the_inputs_and_the_code(tmp_path):
    code = tmp_path / "step.py"
    code.write_text("x = 1\n")
    stamps = {"mesh-d0.38": {"fem": {"size_far_mm": 25.0}}, "fem-d0.38": {"fem": {}},
              "air": {"a": 1}, "loads": {"b": 2}}
    keys = cache_keys(stamps, [code])
    assert set(keys) == {"mesh_d0.38", "sweep_d0.38", "air"}
    assert keys == cache_keys(dict(reversed(stamps.items())), [code])  # order is no input
    other = cache_keys({**stamps, "mesh-d0.38": {"fem": {"size_far_mm": 26.0}}}, [code])
    assert other["mesh_d0.38"] != keys["mesh_d0.38"] and other["air"] == keys["air"]
    code.write_text("x = 2\n")
    assert not set(cache_keys(stamps, [code]).values()) & set(keys.values())


def test_an_entry_is_built_once_under_its_lock(tmp_path):
    """A second make that needs an entry another one is computing waits for it, then finds
    it complete and computes nothing (``false`` as its step would fail if it ran)."""
    entry, marker = tmp_path / "sweep" / "abc", tmp_path / "sweep" / "abc" / "manifest.json"
    entry.parent.mkdir()
    result = {}
    with open(f"{entry}.lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        waiter = threading.Thread(
            target=lambda: result.setdefault("rc", cache.build(entry, marker, ["false"])))
        waiter.start()
        time.sleep(0.3)
        assert waiter.is_alive() and "rc" not in result  # waiting for the lock
        entry.mkdir()
        marker.write_text("{}")  # the first make finished the entry
    waiter.join(10)
    assert result["rc"] == 0
    assert cache.build(tmp_path / "x", tmp_path / "x" / "m", ["false"]) == 1  # no entry: runs


def test_a_copy_is_atomic_and_names_a_missing_file(tmp_path, capsys):
    src, dest = tmp_path / "entry", tmp_path / "out"
    (src / "forces").mkdir(parents=True)
    (src / "forces" / "L150.csv").write_text("s_mm\n1\n")
    assert cache.main(["copy", str(src), str(dest), "forces/L150.csv", "+timing/x.json"]) == 0
    assert (dest / "forces" / "L150.csv").read_text() == "s_mm\n1\n"
    assert not (dest / "timing").exists()
    assert cache.main(["copy", str(src), str(dest), "forces/L075.csv"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "forces/L075.csv: missing from the cache entry" in err[0]
    assert sorted(p.name for p in (dest / "forces").iterdir()) == ["L150.csv"]  # no temporary
