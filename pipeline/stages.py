"""The pipeline's own steps: stamps, point loads, fits, the §3.3 air check and provenance.

Each step reads explicit inputs and writes explicit outputs (atomically), so
the Makefile sees the whole graph. The FE and needle-model steps live in
:mod:`pipeline.fem_stage` and :mod:`pipeline.model_stage`.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import importlib.metadata
import json
import platform
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline import paths
from pipeline.config import Case, Config, resolved
from pipeline.fits import LOADS_COLUMNS, fit_diameter, fits_document, loads_rows, read_loads_table
from pipeline.io import read_columns, write_csv, write_json, write_text
from pipeline.reduce import (
    StageLoads,
    bin_widths,
    cantilever_tip_deflection,
    check_cells,
    reduce_depth,
    reduce_sweep,
)

__all__ = [
    "case_by_tag",
    "read_force_file",
    "run_air_check",
    "run_fits",
    "run_loads",
    "run_provenance",
    "write_targets",
]

#: Packages whose versions are recorded with every result.
PACKAGES = ("numpy", "scipy", "scikit-fem", "gmsh", "meshio", "magpylib", "pyamg", "matplotlib")


def case_by_tag(cfg: Config, tag: str) -> Case:
    """The case whose :func:`pipeline.paths.diameter_tag` is ``tag`` (e.g. ``d0.38``)."""
    for c in cfg.cases:
        if paths.diameter_tag(c.diameter) == tag:
            return c
    tags = ", ".join(paths.diameter_tag(c.diameter) for c in cfg.cases)
    raise ValueError(f"case: no case {tag!r} in config {cfg.name!r} (cases: {tags})")


# ------------------------------------------------------------------ stamps ---


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def config_hash(cfg: Config) -> str:
    """SHA-256 of the resolved config, independent of comments and key order in the file."""
    return hashlib.sha256(_canonical(resolved(cfg)).encode()).hexdigest()


#: ``[fem]`` keys that shape the mesh. Everything else in ``[fem]`` (solver tolerances,
#: load bins, VTU output) changes the sweep but not the mesh.
MESH_KEYS = (
    "air_margin_mm",
    "needle_cells_across",
    "size_growth",
    "size_magnet_mm",
    "size_far_mm",
    "mesh_seed",
    "mesh_threads",
)


def user_files(cfg: Config) -> dict[str, Path]:
    """Input files the config names (centre lines, a B-H curve), by config key, as paths."""
    from fem.materials import NAMED_CURVES

    out = {}
    for i, case in enumerate(cfg.cases):
        if case.centre_line_csv is not None:
            out[f"cases[{i}].centre_line_csv"] = paths.user_file(case.centre_line_csv)
    if cfg.fem.linear_mur is None and cfg.fem.bh_curve not in NAMED_CURVES:
        out["fem.bh_curve"] = paths.user_file(cfg.fem.bh_curve)
    return out


def _file_sha(path: Path | None) -> str | None:
    return _sha256(path) if path is not None and path.is_file() else None


def _stage_inputs(cfg: Config) -> dict[str, Any]:
    """What each stage's outputs depend on, by stamp name (user files by their hash)."""
    r = resolved(cfg)
    files = user_files(cfg)
    bh = {"bh_curve_sha256": _file_sha(files.get("fem.bh_curve"))}
    mesh_fem = {k: v for k, v in r["fem"].items() if k in MESH_KEYS}
    stamps = {}
    for i, (case, raw) in enumerate(zip(cfg.cases, r["cases"], strict=True)):
        geom = {k: raw[k] for k in ("diameter_mm", "arc_tip_deflection_mm")}
        if case.centre_line_csv is not None:
            geom["centre_line_sha256"] = _file_sha(files[f"cases[{i}].centre_line_csv"])
        tag = paths.diameter_tag(case.diameter)
        common = {"magnets": r["magnets"], "sweep": r["sweep"], "case": geom}
        stamps[f"mesh-{tag}"] = {**common, "fem": mesh_fem}
        stamps[f"fem-{tag}"] = {**common, "fem": r["fem"], **bh}
    stamps["loads"] = {"loads": r["loads"]}
    model_cases = [{k: v for k, v in c.items() if k != "arc_tip_deflection_mm"} for c in r["cases"]]
    stamps["model"] = {"cases": model_cases, **{k: r.get(k) for k in ("tissue", "model", "fig10")}}
    # The air check reads E from [model] and the reduction settings from [loads], no more.
    reduction = ("stage_moment_tol", "end_zone_mm")
    stamps["air"] = {
        "magnets": r["magnets"],
        "fem": r["fem"],
        **bh,
        "air_check": r.get("air_check"),
        "youngs_modulus_GPa": r["model"]["youngs_modulus_GPa"],
        "loads": {k: v for k, v in r["loads"].items() if k in reduction},
    }
    return stamps


def _write_if_changed(path: Path, text: str) -> bool:
    if path.exists() and path.read_text() == text:
        return False
    write_text(path, text)
    return True


def _repo_relative(path: Path) -> Path:
    """``path`` relative to the repository root when it lies inside it, else as given."""
    try:
        return path.resolve().relative_to(paths.ROOT)
    except ValueError:
        return path


ORIGIN = "origin.json"


def claim_results(cfg: Config, config_path: Path, results: Path) -> bool:
    """Record which config file owns ``results`` (its path and resolved-config hash), or
    refuse if another config file of the same name already does: two studies must not
    overwrite each other's results. Returns True if the record was (re)written."""
    rel = str(_repo_relative(Path(config_path)))
    origin = results / ORIGIN
    if origin.is_file():
        try:
            owner = json.loads(origin.read_text()).get("config")
        except (json.JSONDecodeError, AttributeError):
            owner = None
        if owner is not None and owner != rel:
            raise ValueError(
                f"name = {cfg.name!r}: {_repo_relative(results)} holds the results of {owner}, "
                f"not {rel}; give this config its own name (e.g. name = "
                f'"{Path(config_path).stem}"), or delete {_repo_relative(results)} and '
                f"build/{cfg.name} to let it take them over"
            )
    doc = {"config": rel, "config_sha256": config_hash(cfg), "name": cfg.name}
    return _write_if_changed(origin, json.dumps(doc, indent=1, sort_keys=True) + "\n")


def _make_words(values) -> str:
    out = []
    for v in values:
        v = str(v)
        if any(c.isspace() for c in v) or any(c in v for c in "#$%:;=*?[]"):
            raise ValueError(f"{v!r}: make cannot use a path with spaces or #$%:;=*?[]")
        out.append(v)
    return " ".join(out)


def validate(cfg: Config) -> None:
    """Everything a later stage would reject, as a one-line ValueError, before any work:
    the FE inputs (:func:`pipeline.fem_stage.validate`) and an insertion deeper than the
    FE sweep (the model would find the fits too short after the whole sweep)."""
    from pipeline import fem_stage

    fem_stage.validate(cfg)
    deepest = cfg.sweep.depths[-1]
    if cfg.model.depth > deepest * (1 + 1e-9):
        raise ValueError(
            f"model.depth_mm = {cfg.model.depth * 1e3:g}: deeper than the FE sweep's deepest "
            f"depth {deepest * 1e3:g} mm (sweep.depths_mm), which the load fits end at"
        )


def write_targets(
    cfg: Config, config_path: Path, out: Path, results: Path | None = None
) -> list[str]:
    """Validate everything later stages would reject, then write the stage stamps (only
    those whose inputs changed), ``targets.mk`` and the results folder's owner record.

    A stamp's modification time is the last time its stage's inputs changed, so
    make rebuilds exactly what a config edit (or an edit of a file it names) affects.
    ``results`` defaults to the config's results folder. Returns the stamps rewritten.
    """
    validate(cfg)
    results = paths.results_dir(cfg.name) if results is None else Path(results)
    _make_words([config_path])
    files = [_repo_relative(f) for f in user_files(cfg).values()]
    claim_results(cfg, config_path, results)
    stamp_dir = out.parent
    changed = [
        name
        for name, inputs in _stage_inputs(cfg).items()
        if _write_if_changed(
            stamp_dir / f"{name}.json", json.dumps(inputs, indent=1, sort_keys=True)
        )
    ]
    lines = [
        f"# Generated from {config_path} by `python -m pipeline targets`; do not edit.",
        f"NAME := {cfg.name}",
        f"OUT := {_repo_relative(results)}",
        f"MESHDIR := {_repo_relative(paths.meshes_dir(cfg.name))}",
        f"STAMPS := {_repo_relative(stamp_dir)}",
        "CASES := " + " ".join(paths.diameter_tag(c.diameter) for c in cfg.cases),
        f"HAS_AIR := {'1' if cfg.air_check is not None else ''}",
        f"HAS_FIG10 := {'1' if cfg.fig10 is not None else ''}",
        f"HAS_CALIBRATION := {'1' if all(c.passive_exp is not None for c in cfg.cases) else ''}",
        "# Files the config names: editing one rewrites the stamps that hash it.",
        f"USER_FILES := {_make_words(files)}",
        f"{_make_words([_repo_relative(out)])}: $(USER_FILES)",
        "",
    ]
    _write_if_changed(out, "\n".join(lines))
    return changed


# ------------------------------------------------------------- point loads ---


def read_force_file(
    path: Path, depth: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(s m, q N/m, ds m or None)`` from a per-depth force CSV (``s_mm, q_N_per_m[, ds_mm]``).

    With ``depth`` (m), the cells must tile [0, depth] (:func:`pipeline.reduce.check_cells`),
    so a table cut short or with a repeated row is an error, not a smaller load.
    """
    cols = read_columns(path, ("s_mm", "q_N_per_m"), ("ds_mm",))
    s = cols["s_mm"] * 1e-3
    ds = cols["ds_mm"] * 1e-3 if "ds_mm" in cols else None
    if depth is not None:
        try:
            if ds is not None:
                check_cells(s, ds, depth)
            else:
                bin_widths(s, depth)
                if depth - s[-1] > 2 * np.max(np.diff(s), initial=0.0):
                    raise ValueError(f"s_mm: samples end at {s[-1] * 1e3:g} mm, short of the tip")
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    return s, cols["q_N_per_m"], ds


def file_hashes(folder: Path, depths: Sequence[float]) -> dict[str, str]:
    """SHA-256 of each depth's force table in ``folder``, by file name (for manifest.json)."""
    return {
        f"{paths.depth_tag(d)}.csv": _sha256(Path(folder) / f"{paths.depth_tag(d)}.csv")
        for d in depths
    }


def _depth_files(cfg: Config, forces_dir: Path) -> list[tuple[float, Path]]:
    """The sweep's force tables; if the sweep's manifest records their hashes, each file
    must still match (a table damaged after the sweep is an error naming it)."""
    manifest = forces_dir / "manifest.json"
    recorded = {}
    if manifest.exists():
        try:
            recorded = json.loads(manifest.read_text()).get("files", {})
        except json.JSONDecodeError:
            raise ValueError(f"{manifest}: not valid JSON (rerun the sweep)") from None
    out = []
    for depth in cfg.sweep.depths:
        f = forces_dir / f"{paths.depth_tag(depth)}.csv"
        if not f.exists():
            raise ValueError(f"{f}: missing force table for depth {depth * 1e3:g} mm")
        if f.name in recorded and recorded[f.name] != _sha256(f):
            raise ValueError(
                f"{f}: changed since the sweep wrote it ({manifest.name} records another "
                "SHA-256): delete the folder and rerun make"
            )
        out.append((depth, f))
    return out


def run_loads(cfg: Config, forces_dir: Path, out: Path) -> tuple[list[StageLoads], float | None]:
    """Reduce one diameter's sweep to point loads and write ``results/loads/d*.csv``."""
    samples = []
    for depth, f in _depth_files(cfg, forces_dir):
        s, q, ds = read_force_file(f, depth)
        samples.append((depth, s, q, ds))
    loads, switch = reduce_sweep(samples, cfg.loads.stage_moment_tol, cfg.loads.end_zone)
    write_csv(out, LOADS_COLUMNS, loads_rows(loads))
    return loads, switch


def run_fits(cfg: Config, loads_files: Sequence[Path], out: Path) -> dict[str, Any]:
    """Fit every diameter's point loads in depth and write ``fits.json``.

    Every warning of the fits (:func:`pipeline.fits.fit_diameter`) is printed to stderr
    as well as recorded in the file.
    """
    entries = []
    for f in loads_files:
        case = case_by_tag(cfg, Path(f).stem)
        table = read_loads_table(f, cfg.sweep.depths)
        entry = fit_diameter(table, round(case.diameter * 1e3, 9), cfg.loads)
        for w in entry["warnings"]:
            print(f"warning: {Path(f).stem}: {w}", file=sys.stderr)
        entries.append(entry)
    doc = fits_document(entries)
    write_json(out, doc)
    return doc


# --------------------------------------------------------------- air check ---


def run_air_check(cfg: Config, out: Path, q_csv: Path) -> dict[str, Any]:
    """The §3.3 in-air check: FE load on the deflected wire → stage-2 point loads → cantilever.

    Writes ``q_csv`` (the FE load) and ``out`` (``air_check.json``).
    """
    from pipeline import fem_stage

    ac = cfg.air_check
    if ac is None:
        raise ValueError("air_check: the config has no [air_check] section")
    cfg = fem_stage.near_face_air_check(cfg)
    info = fem_stage.air_check_load(cfg, q_csv)
    s, q, ds = read_force_file(q_csv, ac.length)
    from needle import section

    EI = section(ac.diameter, cfg.model.youngs_modulus)[0]  # the needle model's own EI
    opts = cfg.loads
    detected = reduce_depth(s, q, ac.length, None, opts.stage_moment_tol, ds, opts.end_zone)
    pl = reduce_depth(s, q, ac.length, 2, opts.stage_moment_tol, ds, opts.end_zone)
    if ds is None:
        ds = bin_widths(s, ac.length)
    tip = cantilever_tip_deflection(pl.forces(), ac.length, EI)
    tip_distributed = cantilever_tip_deflection(list(zip(q * ds, s, strict=True)), ac.length, EI)
    result = {
        "F1_mN": pl.F1 * 1e3,
        "X1_mm": pl.X1 * 1e3,
        "F2_mN": pl.F2 * 1e3,
        "tip_deflection_mm": tip * 1e3,
        "tip_deflection_distributed_mm": tip_distributed * 1e3,
        "measured_mm": ac.measured * 1e3,
        "error_pct": 100 * (tip - ac.measured) / ac.measured if ac.measured else None,
        "detected_stage": detected.stage,
        "offset_to": ac.offset_to,
        "near_face_offset_mm": cfg.air_check.magnet_offset * 1e3,
        "EI_N_m2": EI,
        # Timings stay out, so that two clean runs write identical bytes.
        "fem": {
            k: v for k, v in info.items() if isinstance(v, int | float | str) and "seconds" not in k
        },
    }
    write_json(out, _significant(result))
    return result


def _significant(obj: Any, digits: int = 6) -> Any:
    """Floats rounded to ``digits`` significant digits, as in the CSV tables (solver noise
    in the last bits would otherwise make reruns differ byte for byte)."""
    if isinstance(obj, dict):
        return {k: _significant(v, digits) for k, v in obj.items()}
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}")
    return obj


# -------------------------------------------------------------- provenance ---


def _git_commit() -> str:
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=paths.ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=paths.ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def run_provenance(
    cfg: Config, config_path: Path, out: Path, files: Sequence[Path]
) -> dict[str, Any]:
    """Write the resolved config beside the results and ``provenance.json`` describing them."""
    res_dir = out.parent
    write_json(res_dir / "config.resolved.json", resolved(cfg))
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            versions[pkg] = None
    doc = {
        "config": str(config_path),
        "config_name": cfg.name,
        "config_sha256": config_hash(cfg),
        "git_commit": _git_commit(),
        "python": platform.python_version(),
        "packages": versions,
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "files": {
            str(Path(f).relative_to(res_dir)): _sha256(Path(f)) for f in sorted(map(Path, files))
        },
    }
    write_json(out, doc)
    return doc
