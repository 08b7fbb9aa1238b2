"""The pipeline's own steps: stamps, point loads, fits, the §3.3 air check and provenance.

Each step reads explicit inputs and writes explicit outputs (atomically), so
the Makefile sees the whole graph. The FE and needle-model steps live in
:mod:`pipeline.fem_stage` and :mod:`pipeline.model_stage`.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import importlib.metadata
import json
import math
import platform
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline import paths
from pipeline.config import Case, Config, resolved
from pipeline.fits import LOADS_COLUMNS, fit_diameter, fits_document, loads_rows, read_loads_csv
from pipeline.io import read_columns, write_csv, write_json, write_text
from pipeline.reduce import (
    PointLoads,
    bin_widths,
    cantilever_tip_deflection,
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


def _stage_inputs(cfg: Config) -> dict[str, Any]:
    """What each stage's outputs depend on, by stamp name."""
    r = resolved(cfg)
    fem_common = {"magnets": r["magnets"], "fem": r["fem"], "sweep": r["sweep"]}
    stamps = {}
    for case, raw in zip(cfg.cases, r["cases"], strict=True):
        geom = {k: raw.get(k) for k in ("diameter_mm", "arc_tip_deflection_mm")}
        if case.centre_line_csv is not None:
            line = Path(case.centre_line_csv)
            line = line if line.is_absolute() else paths.ROOT / line
            geom["centre_line_sha256"] = _sha256(line) if line.exists() else None
        stamps[f"fem-{paths.diameter_tag(case.diameter)}"] = {**fem_common, "case": geom}
    stamps["loads"] = {"loads": r["loads"]}
    model_cases = [{k: v for k, v in c.items() if k != "arc_tip_deflection_mm"} for c in r["cases"]]
    stamps["model"] = {"cases": model_cases, **{k: r.get(k) for k in ("tissue", "model", "fig10")}}
    if cfg.loads.mode != "point_loads":  # the default leaves the stamp as it was
        stamps["model"]["loads_mode"] = cfg.loads.mode
    stamps["couple"] = {
        k: r.get(k)
        for k in ("cases", "sweep", "magnets", "fem", "loads", "tissue", "model", "coupling")
    }
    stamps["air"] = {
        "magnets": r["magnets"],
        "fem": r["fem"],
        "air_check": r.get("air_check"),
        "model": r["model"],
        "loads": r["loads"],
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


def write_targets(cfg: Config, config_path: Path, out: Path) -> list[str]:
    """Write the stage stamps (only those whose inputs changed) and ``targets.mk``.

    A stamp's modification time is the last time its stage's inputs changed, so
    make rebuilds exactly what a config edit affects. Returns the stamps rewritten.
    """
    stamp_dir = out.parent
    changed = [
        name
        for name, inputs in _stage_inputs(cfg).items()
        if _write_if_changed(
            stamp_dir / f"{name}.json", json.dumps(inputs, indent=1, sort_keys=True)
        )
    ]
    res = _repo_relative(paths.results_dir(cfg.name))
    mesh = _repo_relative(paths.meshes_dir(cfg.name))
    lines = [
        f"# Generated from {config_path} by `python -m pipeline targets`; do not edit.",
        f"NAME := {cfg.name}",
        f"OUT := {res}",
        f"MESHDIR := {mesh}",
        f"STAMPS := {_repo_relative(stamp_dir)}",
        "CASES := " + " ".join(paths.diameter_tag(c.diameter) for c in cfg.cases),
        f"HAS_AIR := {'1' if cfg.air_check is not None else ''}",
        f"HAS_FIG10 := {'1' if cfg.fig10 is not None else ''}",
        f"HAS_CALIBRATION := {'1' if all(c.passive_exp is not None for c in cfg.cases) else ''}",
        f"LOADS_MODE := {cfg.loads.mode}",
        f"COUPLING := {cfg.coupling.mode if cfg.coupling is not None else 'measured_arc'}",
        "",
    ]
    _write_if_changed(out, "\n".join(lines))
    return changed


# ------------------------------------------------------------- point loads ---


def read_force_file(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(s m, q N/m, ds m or None)`` from a per-depth force CSV (``s_mm, q_N_per_m[, ds_mm]``)."""
    cols = read_columns(path, ("s_mm", "q_N_per_m"), ("ds_mm",))
    ds = cols["ds_mm"] * 1e-3 if "ds_mm" in cols else None
    return cols["s_mm"] * 1e-3, cols["q_N_per_m"], ds


def _depth_files(cfg: Config, forces_dir: Path) -> list[tuple[float, Path]]:
    out = []
    for depth in cfg.sweep.depths:
        f = forces_dir / f"{paths.depth_tag(depth)}.csv"
        if not f.exists():
            raise ValueError(f"{f}: missing force table for depth {depth * 1e3:g} mm")
        out.append((depth, f))
    return out


def run_loads(cfg: Config, forces_dir: Path, out: Path) -> tuple[list[PointLoads], float | None]:
    """Reduce one diameter's sweep to point loads and write ``results/loads/d*.csv``."""
    samples = []
    for depth, f in _depth_files(cfg, forces_dir):
        s, q, ds = read_force_file(f)
        samples.append((depth, s, q, ds))
    loads, switch = reduce_sweep(samples, cfg.loads.stage_moment_tol, cfg.loads.end_zone)
    write_csv(out, LOADS_COLUMNS, loads_rows(loads))
    return loads, switch


def run_fits(cfg: Config, loads_files: Sequence[Path], out: Path) -> dict[str, Any]:
    """Fit every diameter's point loads in depth and write ``fits.json``."""
    entries = []
    for f in loads_files:
        case = case_by_tag(cfg, Path(f).stem)
        entries.append(fit_diameter(read_loads_csv(f), round(case.diameter * 1e3, 6), cfg.loads))
    doc = fits_document(entries)
    write_json(out, doc)
    return doc


# --------------------------------------------------------------- air check ---


def second_moment(diameter: float) -> float:
    """Second moment of area (m⁴) of a solid round wire of ``diameter`` (m)."""
    return math.pi * diameter**4 / 64


def run_air_check(cfg: Config, out: Path, q_csv: Path) -> dict[str, Any]:
    """The §3.3 in-air check: FE load on the deflected wire → stage-2 point loads → cantilever.

    Writes ``q_csv`` (the FE load) and ``out`` (``air_check.json``).
    """
    from pipeline import fem_stage

    ac = cfg.air_check
    if ac is None:
        raise ValueError("air_check: the config has no [air_check] section")
    if ac.offset_to == "centre":
        # The FE stage places the magnets by their near face: convert the centre offset.
        from fem import magnets_bounding_box

        lo, hi = magnets_bounding_box(cfg.magnets)
        near_face = ac.magnet_offset - 0.5 * (hi[1] - lo[1])
        cfg = dataclasses.replace(cfg, air_check=dataclasses.replace(ac, magnet_offset=near_face))
    info = fem_stage.air_check_load(cfg, q_csv)
    s, q, ds = read_force_file(q_csv)
    EI = cfg.model.youngs_modulus * second_moment(ac.diameter)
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
