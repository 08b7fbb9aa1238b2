"""Probed faults of issue 30: foreign fits and loads, absurd inputs, stale comparison rows,
incomplete reports, too small studies, a non-reproducible gel FE, damaged files that never
healed, and messages that named no file. The number in a test's name is the item it covers;
each failed on the code before its fix.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pipeline.cli.main import main
from pipeline.config import paths

ROOT = paths.ROOT
SMOKE = paths.CONFIGS / "smoke.toml"


def config(tmp: Path, body: str, base: Path = SMOKE, name: str = "faulty") -> Path:
    """A config extending ``base`` with ``body`` (TMP replaced by the folder)."""
    cfg = tmp / f"{name}.toml"
    cfg.write_text(f'extends = "{base}"\nname = "{name}"\n'
                   + textwrap.dedent(body).replace("TMP", str(tmp)))
    return cfg


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


# ------------------------------------------- item 13: the gel FE is bit-reproducible ---

GEL_RUN = """
import sys
from tissue.gel_fe import Block, MeshSettings, gel_foundation_modes
r = gel_foundation_modes(1.0, 0.49, 0.38e-3, 10e-3, modes=[("tip", 2e-3), ("uniform", None)],
                         block=Block(20e-3, 20e-3, 20e-3, 20e-3),
                         mesh=MeshSettings(wall_cells=1.0, growth=0.8, size_far=10e-3,
                                           layer_max=5e-3), solver=sys.argv[1])
print(" ".join(f"{x.K_T.hex()} {x.k_a.hex()}" for x in r))
"""


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["direct", "minres"])
def test_13_two_gel_solves_in_separate_processes_give_identical_bytes(solver):
    """A small gel block (two lateral modes and the axial one, about 18k unknowns, enough
    for a multilevel AMG hierarchy) solved in two fresh interpreters, at the thread count
    make pins: the same bits, by either solver (METIS's order is seeded; pyamg's random
    start vector made MINRES's differ in the 7th digit)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    procs = [subprocess.Popen([sys.executable, "-c", GEL_RUN, solver], env=env, cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    out = [p.communicate(timeout=900) for p in procs]
    assert all(p.returncode == 0 for p in procs), [e for _, e in out]
    first, second = (o.strip() for o, _ in out)
    assert first and first == second


def test_13_the_solver_leaves_the_callers_random_numbers_alone():
    """pyamg draws from NumPy's legacy global generator: the seeded block restores it."""
    import numpy as np

    from tissue.gel_fe.solver import seeded_global_rng

    legacy = np.random  # noqa: NPY002 - the generator pyamg uses is the one under test
    legacy.seed(5)
    want = legacy.rand(3)
    legacy.seed(5)
    with seeded_global_rng():
        inside = legacy.rand(3)
    assert np.array_equal(legacy.rand(3), want)
    with seeded_global_rng():
        assert np.array_equal(legacy.rand(3), inside)


# ------------------------------ items 14, 15: a full disk under meshes/, damaged caches ---


@pytest.fixture(scope="module")
def smoke_mesh(tmp_path_factory) -> Path:
    """The smoke config's coarse 0.38 mm mesh (seconds)."""
    out = tmp_path_factory.mktemp("mesh") / "d0.38.msh"
    assert main(["mesh", "--config", str(SMOKE), "--case", "d0.38", "--out", str(out)]) == 0
    return out


def _full_disk(monkeypatch):
    """gmsh's write as on a full disk: the file cut short, no error, no free blocks."""
    import gmsh

    real_write, real_statvfs = gmsh.write, os.statvfs

    def write(path):
        real_write(path)
        data = Path(path).read_bytes()
        Path(path).write_bytes(data[: len(data) // 2])

    def statvfs(path):
        s = real_statvfs(path)
        return os.statvfs_result((s.f_bsize, s.f_frsize, s.f_blocks, 0, 0, s.f_files,
                                  s.f_ffree, s.f_favail, s.f_flag, s.f_namemax))

    monkeypatch.setattr(gmsh, "write", write)
    monkeypatch.setattr(os, "statvfs", statvfs)


@pytest.mark.slow
def test_14_a_full_disk_under_meshes_is_one_line_enospc_and_keeps_no_mesh(
        tmp_path, capsys, monkeypatch):
    _full_disk(monkeypatch)
    out = tmp_path / "meshes" / "d0.38.msh"
    assert main(["mesh", "--config", str(SMOKE), "--case", "d0.38", "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert err.startswith(f"error: {out}: ") and "ENOSPC" in err, err
    assert not [p for p in out.parent.iterdir()], "a truncated mesh (or temporary) was kept"


def test_14_a_complete_mesh_file_passes_the_write_check(smoke_mesh):
    from fem.volume.gmsh_model import check_msh_written

    check_msh_written(smoke_mesh)  # the binary msh 4.1 gmsh writes ends with $EndElements


@pytest.mark.parametrize("keep", [0.0, 0.3, 0.7, 0.999])
def test_15_a_truncated_mesh_is_named_with_how_to_rebuild_it(smoke_mesh, tmp_path, keep):
    from fem.volume.mesh import load_mesh

    cut = tmp_path / "d0.38.msh"
    data = smoke_mesh.read_bytes()
    cut.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(ValueError) as info:
        load_mesh(cut, 1, 1)
    msg = str(info.value)
    assert msg.startswith(str(cut)) and "rerun make" in msg and "\n" not in msg


def _fake_gel_solver(monkeypatch) -> list:
    """The gel FE's solve replaced by fixed numbers (the cache's logic, in milliseconds)."""
    from tissue.gel_fe import stiffness

    calls = []

    def solve(nu, d, L, shapes, block, mesh, solver="auto"):
        calls.append(len(shapes))
        return [0.5] * len(shapes), 0.25, {"n_elements": 1, "n_unknowns": 1, "iterations": 1,
                                          "solve_cpu_s": 0.0, "solve_wall_s": 0.0}

    monkeypatch.setattr(stiffness, "_solve_modes", solve)
    return calls


@pytest.mark.parametrize("damage", [
    lambda text: text[: len(text) // 2],                      # cut short
    lambda text: "",                                          # empty
    lambda text: "[1, 2]",                                    # JSON, not a record
    lambda text: text.replace('"K_T_per_E"', '"K_T"'),        # a record without its number
    lambda text: text.replace('"schema"', '"schema_old"'),    # another key's record
])
def test_15_a_corrupt_gel_cache_entry_is_named_and_solved_again(damage, tmp_path, monkeypatch,
                                                                capsys):
    from tissue.gel_fe import gel_foundation, is_cached

    calls = _fake_gel_solver(monkeypatch)
    args = dict(E=2.0, nu=0.49, d=0.38e-3, L=0.15)
    first = gel_foundation(**args, cache_dir=tmp_path)
    (entry,) = tmp_path.glob("gel_fe_*.json")
    entry.write_text(damage(entry.read_text()))
    assert not is_cached(0.49, 0.38e-3, 0.15, cache_dir=tmp_path)
    again = gel_foundation(**args, cache_dir=tmp_path)
    assert calls == [1, 1] and again.K_T == first.K_T == 1.0 and not again.cached
    err = capsys.readouterr().err.strip().splitlines()
    assert err and all(str(entry) in line and "solving again" in line for line in err), err
    assert gel_foundation(**args, cache_dir=tmp_path).cached  # healed: read, not solved
    assert calls == [1, 1]


# ----------------------------------- items 4, 5: fits and loads of another config -------

PAPER_FITS = ROOT / "tests" / "data" / "paper" / "fits.json"


def _without_provenance(tmp: Path) -> Path:
    doc = json.loads(PAPER_FITS.read_text())
    doc.pop("provenance")
    out = tmp / "fits.json"
    out.write_text(json.dumps(doc))
    return out


@pytest.mark.parametrize("fits, says", [
    (lambda tmp: PAPER_FITS, "made from config 'paper'"),
    (_without_provenance, "records no provenance"),
])
def test_04_model_refuses_fits_of_another_config(fits, says, tmp_path, capsys):
    out = tmp_path / "out"
    path = fits(tmp_path)
    assert main(["model", "--config", str(SMOKE), "--fits", str(path), "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert str(path) in err and says in err and "'smoke'" in err
    assert not out.exists()


PAPER_LOADS = ROOT / "tests" / "data" / "paper" / "d0.38.csv"


def _copied(tmp: Path, with_record: bool, edit=None) -> Path:
    import shutil

    table = tmp / "d0.38.csv"
    shutil.copy(PAPER_LOADS, table)
    if with_record:
        shutil.copy(PAPER_LOADS.with_name("d0.38.provenance.json"),
                    table.with_name("d0.38.provenance.json"))
    if edit is not None:
        table.write_text(edit(table.read_text()))
    return table


def _first_load_retyped(text: str) -> str:
    """The first row's F_mN written with one more digit: the same number, other bytes."""
    lines = text.splitlines()
    cells = lines[1].split(",")
    cells[2] += "0"
    lines[1] = ",".join(cells)
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("config_file, table, says", [
    # the printed magnet datums: the default's sweep and needles, other magnets
    ("paper_printed.toml", lambda tmp: PAPER_LOADS, "made from config 'paper'"),
    ("paper.toml", lambda tmp: _copied(tmp, False), "no provenance record"),
    ("paper.toml", lambda tmp: _copied(tmp, True, _first_load_retyped),
     "changed since the loads step wrote it"),
])
def test_05_fits_refuse_loads_of_another_config(config_file, table, says, tmp_path, capsys):
    out = tmp_path / "fits.json"
    path = table(tmp_path)
    argv = ["fits", "--config", str(paths.CONFIGS / config_file), "--out", str(out), str(path)]
    assert main(argv) == 2
    err = one_line_error(capsys)
    assert str(path) in err and says in err, err
    assert not out.exists()



# ------------------------------------------- item 23: every damaged file named -----------


@pytest.mark.parametrize("text", ['{"config": "configs/paper.toml", "files": {', "[1, 2]", "\x00"])
def test_23_a_corrupt_provenance_json_is_named_by_the_report(text, tmp_path, capsys):
    from pipeline.report.__main__ import main as report_main

    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "provenance.json").write_text(text)
    assert report_main(["run", "--dir", str(folder)]) == 2
    err = one_line_error(capsys)
    assert str(folder / "provenance.json") in err, err
    assert not (folder / "report.html").exists()


@pytest.mark.parametrize("code", ["ENOSPC", "EFBIG"])
def test_23_a_write_fault_without_a_file_name_names_the_target(code, tmp_path, capsys,
                                                               monkeypatch):
    """A full disk (or ``ulimit -f``) fails the write itself, whose error carries no file
    name: the message said ``output:``."""
    import errno
    import pathlib

    real = pathlib.Path.write_bytes

    def write_bytes(self, data):
        if self.name.startswith(".") and ".tmp" in self.name:
            number = getattr(errno, code)
            raise OSError(number, os.strerror(number))
        return real(self, data)

    monkeypatch.setattr(pathlib.Path, "write_bytes", write_bytes)
    out = tmp_path / "out"
    assert main(["model", "--config", str(SMOKE), "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert err.startswith(f"error: {out / 'table1.csv'}: ") and code in err, err
    assert "output:" not in err


# ---------------------------- items 6, 22, 24: what check refuses, in one line ------------

ELASTIC = paths.CONFIGS / "paper_elastic.toml"


def check(body: str, base: Path = SMOKE):
    def build(tmp):
        return ["check", "--config", str(config(tmp, body, base))]

    return build


# item: (argv builder, texts the one-line error must contain)
CHECK_CASES = {
    "06_E_T_in_Pa": (check("[tissue]\nyoungs_modulus_kPa = 25600\n", ELASTIC),
                     ["tissue.youngs_modulus_kPa = 25600", "<= 1000 kPa", "Pa or MPa"]),
    "06_E_T_in_MPa": (check("[tissue]\nyoungs_modulus_kPa = 0.0256\n", ELASTIC),
                      ["tissue.youngs_modulus_kPa = 0.0256", ">= 0.1"]),
    "06_E_T_in_Pa_given_foundation": (check("[tissue]\nyoungs_modulus_kPa = 22290\n"),
                                      ["tissue.youngs_modulus_kPa = 22290"]),
    "22_nu_negative_gel_fe": (check("[tissue]\npoisson_ratio = -0.9\n", ELASTIC),
                              ["tissue.poisson_ratio = -0.9", '"fe"', "0 < nu"]),
    "22_nu_zero_gel_fe": (check("[tissue]\npoisson_ratio = 0.0\n", ELASTIC),
                          ["tissue.poisson_ratio = 0", "0 < nu"]),
}


def test_06_plausible_moduli_still_pass(tmp_path, capsys):
    for kpa in (0.1, 25.6, 1000.0):
        assert main(check(f"[tissue]\nyoungs_modulus_kPa = {kpa}\n", ELASTIC)(tmp_path)) == 0
    capsys.readouterr()


def test_22_closed_forms_take_a_negative_nu(tmp_path, capsys):
    body = '[tissue]\npoisson_ratio = -0.5\nfoundation_method = "vesic_embedded"\n'
    assert main(check(body, ELASTIC)(tmp_path)) == 0
    capsys.readouterr()


def centre_line(tmp: Path, step_mm: float) -> str:
    """A straight centre line to 150 mm, sampled every 1 mm but for one gap of ``step_mm``."""
    x = [0.0]
    while x[-1] < 150.0:
        x.append(x[-1] + (step_mm if len(x) == 40 else 1.0))
    path = tmp / "line.csv"
    path.write_text("x_mm,y_mm\n" + "".join(f"{v:.6f},0\n" for v in x))
    return str(path)


def with_gap(step_mm: float):
    def build(tmp):
        body = f"""
        [[cases]]
        diameter_mm = 0.38
        insertion_force_mN = 10.0
        centre_line_csv = "{centre_line(tmp, step_mm)}"
        """
        return ["check", "--config", str(config(tmp, body))]

    return build


def tissue_cli(command: str, record: str, *options: str):
    def build(tmp):
        (tmp / "rec.csv").write_text(record)
        return ["tissue", command, str(tmp / "rec.csv"), *options, "--out", str(tmp / "r.json")]

    return build


INDENTATION_NAN = "depth_mm,force_N\n" + "".join(
    f"{d * 0.1:.2f},{'nan' if d == 7 else f'{(d * 0.1) ** 1.5 * 1e-3:.6f}'}\n" for d in range(40))
INSERTION_BACKWARDS = "displacement_mm,force_N\n" + "".join(
    f"{x},{0.01 * x}\n" for x in [*range(0, 30), 12, *range(30, 60)])

CHECK_CASES.update({
    "24_gap_just_over_5mm": (with_gap(5.00004), ["rows 39 and 40 are 5.00004 mm apart",
                                                 "at most 5 mm apart"]),
    "24_bh_curve_name_mistyped": (check('[fem]\nbh_curve = "musicwire"\n'),
                                  ["fem.bh_curve", "file not found", "'music_wire'"]),
    "24_tissue_nan_row": (tissue_cli("modulus", INDENTATION_NAN, "--poisson", "0.49"),
                          ["pass --drop-nan"]),
    "24_tissue_rows_backwards": (tissue_cli("toughness", INSERTION_BACKWARDS,
                                            "--sample-length-mm", "20", "--diameter-mm", "0.5"),
                                 ["pass --sort"]),
})


# ----------------------------- items 12, 17: too small a study, a scheduler that is not ---

TOY_BANDS = """
name = "toyfault"
[method]
name = "bands"
samples = {samples}
seed = 1
[model]
name = "toy"
[[inputs]]
name = "x1"
range = [0.0, 1.0]
reason = "test"
[[inputs]]
name = "x2"
range = [0.0, 1.0]
reason = "test"
"""


def study_cli(samples: int, *extra: str):
    def build(tmp):
        path = tmp / "study.toml"
        path.write_text(TOY_BANDS.format(samples=samples))
        return ["study", "--config", str(path), "--workers", "0", "--out", str(tmp / "out"),
                "--cache", str(tmp / "cache"), *extra]

    return build


CHECK_CASES.update({
    f"12_bands_of_{n}_samples": (study_cli(n), [f"method.samples = {n}", "at least 20"])
    for n in (2, 4, 19)
})


def test_12_a_bands_study_of_20_samples_runs(tmp_path, capsys):
    assert main(study_cli(20)(tmp_path)) == 0
    capsys.readouterr()
    assert (tmp_path / "out" / "active_bands.csv").is_file()


class _Service:
    """A TCP service on localhost that is not Dask: it greets with ``banner`` (or stays
    silent) and keeps the connection open."""

    def __init__(self, banner: bytes | None):
        import socket
        import threading

        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.banner, self.conns = banner, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.banner is not None:
                conn.sendall(self.banner)

    def close(self):
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.mark.parametrize("banner, says", [
    (b"SSH-2.0-OpenSSH_9.6\r\n", "answered 'SSH-2.0-OpenSSH_9.6'"),
    (b"220 mail.example ESMTP\r\n", "answered '220 mail.example ESMTP'"),
    (b"hi", "sent 'hi' and went quiet"),
    (None, "nothing answered within"),
])
def test_17_a_scheduler_address_that_is_not_dask(banner, says, tmp_path, capsys, monkeypatch):
    import time

    import pipeline.studies.scheduler as scheduler

    monkeypatch.setattr(scheduler, "CONNECT_TIMEOUT_S", 1.0)
    monkeypatch.setattr(scheduler.check_scheduler, "__defaults__", (1.0,))
    service = _Service(banner)
    try:
        t0 = time.perf_counter()
        rc = main(study_cli(20, "--scheduler", service.address)(tmp_path))
        elapsed = time.perf_counter() - t0
    finally:
        service.close()
    assert rc == 2
    err = one_line_error(capsys)
    assert f"--scheduler {service.address}" in err and says in err, err
    assert elapsed < 30
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


def test_17_nothing_listening_is_one_line(tmp_path, capsys):
    import socket

    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]  # closed again: nothing listens there
    assert main(study_cli(20, "--scheduler", f"127.0.0.1:{port}")(tmp_path)) == 2
    err = one_line_error(capsys)
    assert "cannot connect" in err and f"127.0.0.1:{port}" in err


# --------------------------------- item 11: the report of an incomplete folder says so ---


@pytest.fixture(scope="module")
def passive_run(tmp_path_factory) -> Path:
    """A complete small results folder: the smoke config's passive model outputs and their
    provenance.json, as make writes them."""
    out = tmp_path_factory.mktemp("run") / "results"
    assert main(["model", "--config", str(SMOKE), "--out", str(out)]) == 0
    files = sorted(str(p) for p in out.rglob("*") if p.is_file() and "timing" not in p.parts)
    assert main(["provenance", "--config", str(SMOKE), "--out", str(out / "provenance.json"),
                 *files]) == 0
    return out


def _report(folder: Path, capsys) -> dict:
    from pipeline.report.__main__ import main as report_main
    from pipeline.report.check import static_check
    from pipeline.report.collect import collect

    assert report_main(["run", "--dir", str(folder)]) == 0
    capsys.readouterr()
    doc = collect(folder)
    md = (folder / "report.md").read_text()
    return {"warnings": [w["text"] for w in doc["warnings"]], "md": md,
            "static": static_check(folder / "report.html")}


@pytest.mark.parametrize("damage, says, refused", [
    (lambda f: (f / "table1.csv").unlink(), "table1.csv is missing", True),
    (lambda f: (f / "figures" / "fig9.png").unlink(), "figures/fig9.png is missing", True),
    (lambda f: (f / "fig9_shapes.csv").write_text("x\n"), "fig9_shapes.csv changed since",
     True),
    # an unfinished run: said so (in its status too), and make report-check may draw it
    (lambda f: (f / "provenance.json").unlink(), "provenance.json is missing", False),
])
def test_11_the_report_of_an_incomplete_folder_says_what_is_missing(
        damage, says, refused, passive_run, tmp_path, capsys):
    import shutil

    folder = shutil.copytree(passive_run, tmp_path / "results")
    assert _report(folder, capsys)["static"] == []  # complete: nothing to say
    damage(folder)
    rep = _report(folder, capsys)
    assert any(says in w for w in rep["warnings"]), rep["warnings"]
    assert says in rep["md"] and "None recorded." not in rep["md"]
    flagged = [p for p in rep["static"] if "missing or changed result file" in p]
    assert bool(flagged) == refused, rep["static"]


# ---------------------------------- item 9: a comparison row is that of the config now ---


def test_09_compare_lists_a_changed_config_as_stale_not_current(passive_run, tmp_path):
    import shutil

    from pipeline.report.compare import collect_compare

    configs = tmp_path / "configs"
    configs.mkdir()
    for name in ("paper.toml", "smoke.toml"):
        shutil.copy(paths.CONFIGS / name, configs / name)
    results = tmp_path / "results"
    folder = shutil.copytree(passive_run, results / "smoke")
    (folder / "origin.json").write_text(json.dumps({"config": "configs/smoke.toml",
                                                    "name": "smoke"}))
    rows = collect_compare(configs, results, results)
    assert [r["config"] for r in rows["rows"]] == ["configs/smoke.toml"]
    smoke = configs / "smoke.toml"
    smoke.write_text(smoke.read_text().replace("n_elements = 4", "n_elements = 6"))
    rows = collect_compare(configs, results, results)
    assert rows["rows"] == []
    (stale,) = [m for m in rows["missing"] if m["config"] == "configs/smoke.toml"]
    assert stale["why"].startswith("stale: configs/smoke.toml changed since")
    assert stale["command"] == "make smoke"


@pytest.mark.parametrize("kind", sorted(CHECK_CASES))
def test_check_refuses_in_one_line_and_writes_nothing(kind, tmp_path, capsys):
    build, texts = CHECK_CASES[kind]
    argv = build(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    assert main(argv) == 2
    err = one_line_error(capsys)
    assert all(t in err for t in texts), err
    assert sorted(tmp_path.rglob("*")) == before
