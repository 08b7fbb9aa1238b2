"""Thin glue between the pipeline and :mod:`fem`: meshes, the depth sweep and the §3.3 air check.

Load files (one per depth, ``L{depth_mm:03d}.csv``) have the columns

* ``s_mm`` — bin centre, arc length from the base; ``ds_mm`` — bin width. The bins are
  uniform (``fem.bin_width``) and tile [0, L], except that the last one is split to end
  in a narrow **tip bin** (0.05 mm) that carries the tip point load;
* ``q_N_per_m`` — transverse load, positive toward the magnet (+y side of the needle),
  statically equivalent to the magnetic force **and couple** (Kelvin + couple method):
  q − dm/ds, with the tip point load m(L) in the tip bin (as P/ds) and the base point
  load −m(0) in the first bin. Σ q ds is the total transverse force; the moment about the
  base is kept to P·0.025 mm;
* ``q_distributed_N_per_m`` and ``tip_point_N`` — the same load with the tip point load
  kept apart (``tip_point_N`` is non-zero in the last row only: a point force at s = L);
* ``q_eggshell_N_per_m`` — the independent virtual-work (eggshell) load, same layout;
* ``q_kelvin_raw_N_per_m`` and ``m_kelvin_N`` — the Kelvin force density alone and the
  couple density (N·m/m), for diagnosis.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fem import (
    NeedleArc,
    NeedlePolyline,
    arc_radius,
    check_layout,
    mesh_geometry,
    needle_material,
    place_magnets,
)
from fem.study import COLUMNS, NeedleStudy
from pipeline import paths
from pipeline.io import atomic_path, read_columns, write_csv

__all__ = ["air_check_load", "build_mesh", "needle_arc", "sweep"]


def read_centre_line(path: str | Path) -> np.ndarray:
    """Vertices (k, 3) m of a centre-line CSV with columns ``x_mm, y_mm`` (base first)."""
    p = Path(path)
    cols = read_columns(
        p if p.is_absolute() else paths.ROOT / p,
        ("x_mm", "y_mm"),
        what=f"centre_line_csv = {str(path)!r}",
    )
    xy = np.c_[cols["x_mm"], cols["y_mm"]] * 1e-3
    return np.c_[xy, np.zeros(len(xy))]


def needle_arc(cfg, case) -> NeedleArc | NeedlePolyline:
    """The FE needle of one case, cut at every sweep depth: an arc of ``cfg.sweep.arc_length``
    through the measured tip deflection, or the case's centre line when it gives one."""
    if case.centre_line_csv is not None:
        vertices = read_centre_line(case.centre_line_csv)
        return NeedlePolyline(case.diameter, tuple(map(tuple, vertices)), tuple(cfg.sweep.depths))
    radius = arc_radius(
        cfg.sweep.arc_length, case.arc_tip_deflection, "cases.arc_tip_deflection_mm"
    )
    bend = -1 if cfg.sweep.arc_bend == "away" else 1
    return NeedleArc(case.diameter, radius, bend, tuple(cfg.sweep.depths))


def _validate(cfg, magnets, needle: NeedleArc | NeedlePolyline) -> None:
    """Every bad input is a one-line ValueError before anything is written."""
    check_layout(tuple(magnets), needle)
    needle_material(cfg.fem.bh_curve, cfg.fem.linear_mur)


def build_mesh(cfg, case, out_path: Path) -> dict:
    """Mesh one needle diameter (one mesh serves every depth) and write it atomically.

    Returns ``{"nodes", "tets", "seconds", "h_needle_m"}``.
    """
    needle = needle_arc(cfg, case)
    _validate(cfg, cfg.magnets, needle)
    with atomic_path(out_path) as tmp:
        return mesh_geometry(tuple(cfg.magnets), needle, cfg.fem, tmp)


def _progress(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, unit="depth", dynamic_ncols=True)


def _is_vtu_depth(cfg, depth: float) -> bool:
    return any(abs(depth - d) < 1e-9 for d in cfg.fem.vtu_depths)


def sweep(cfg, case, mesh_path: Path | None, forces_dir: Path, fields_dir: Path) -> list[dict]:
    """Solve every depth of ``cfg.sweep.depths`` and write the loads, with the solver of
    ``cfg.fem.solver``: "fe" on one mesh (warm starts), "wire" (:mod:`fem.wire`, no mesh:
    ``mesh_path`` is ignored, no fields are written).

    Writes ``forces_dir/L{depth:03d}.csv`` per depth and, for the FE and the depths in
    ``cfg.fem.vtu_depths``, ``fields_dir/L{depth:03d}.vtu`` (B, H, M in the steel and in
    the air farther than ``cfg.fem.vtu_radius`` from it). Returns one info dict per depth.
    """
    needle = needle_arc(cfg, case)
    _validate(cfg, cfg.magnets, needle)
    if cfg.fem.solver == "wire":
        return _wire_sweep(cfg, case, needle, forces_dir)
    if mesh_path is None:
        raise ValueError("mesh: the FE solver needs a mesh (--mesh)")
    study = NeedleStudy(mesh_path, tuple(cfg.magnets), needle, cfg.fem)
    out = []
    bar = _progress(len(needle.cuts), f"FE d={case.diameter * 1e3:.2f} mm")
    try:
        for k, depth in enumerate(needle.cuts):
            t0 = time.perf_counter()
            sol = study.solve_cut(k)
            res = study.loads(k, sol)
            tag = paths.depth_tag(depth)
            write_csv(Path(forces_dir) / f"{tag}.csv", COLUMNS, res.rows())
            if _is_vtu_depth(cfg, depth):
                with atomic_path(Path(fields_dir) / f"{tag}.vtu") as tmp:
                    study.field_mesh(sol, cfg.fem.vtu_radius).write(str(tmp), compression="lzma")
            info = dict(res.info, seconds=time.perf_counter() - t0)
            out.append(info)
            bar.set_postfix(newton=sol.iterations, F_mN=f"{info['total_force_N'] * 1e3:.2f}")
            bar.update(1)
    finally:
        bar.close()
    if out:
        out[0]["setup_seconds"] = study.setup_seconds
    return out


def _wire_sweep(cfg, case, needle, forces_dir: Path) -> list[dict]:
    from fem import wire

    state = wire.prepare(tuple(cfg.magnets), needle, cfg.fem)
    out = []
    for depth in needle.cuts:
        t0 = time.perf_counter()
        res = wire.solve_depth(None, needle, float(depth), cfg.fem, state=state)
        write_csv(Path(forces_dir) / f"{paths.depth_tag(depth)}.csv", COLUMNS, res.rows())
        out.append(dict(res.info, seconds=time.perf_counter() - t0))
    if out:
        out[0]["setup_seconds"] = state.setup_seconds
    return out


def air_check_load(cfg, out_csv: Path) -> dict:
    """The §3.3 in-air check: the wire of ``cfg.air_check`` bent toward the magnet(s), placed
    ``magnet_offset`` from the needle line; solve and write q(s) like a sweep file.

    Returns the mesh and solve figures and the total force / base moment (SI).
    """
    ac = cfg.air_check
    if ac is None:
        raise ValueError("air_check: the config has no [air_check] section")
    magnets = place_magnets(tuple(cfg.magnets), ac.magnet_offset)
    radius = arc_radius(ac.length, ac.deflection, "air_check.deflection_mm")
    needle = NeedleArc(ac.diameter, radius, 1, (ac.length,))
    _validate(cfg, magnets, needle)
    if cfg.fem.solver == "wire":
        from fem import wire

        res = wire.solve_depth(magnets, needle, ac.length, cfg.fem)
        write_csv(out_csv, COLUMNS, res.rows())
        info = dict(res.info, arc_radius_m=radius)
        info["magnet_shift_y_m"] = float(magnets[0].centre[1] - cfg.magnets[0].centre[1])
        return {k: v for k, v in info.items() if not isinstance(v, list | np.ndarray)}
    with tempfile.TemporaryDirectory(prefix="fem-air-") as tmp:
        mesh_path = Path(tmp) / "air_check.msh"
        minfo = mesh_geometry(magnets, needle, cfg.fem, mesh_path)
        study = NeedleStudy(mesh_path, magnets, needle, cfg.fem)
        sol = study.solve_cut(0)
        res = study.loads(0, sol)
    write_csv(out_csv, COLUMNS, res.rows())
    info = dict(res.info)
    info.update(
        mesh_nodes=minfo["nodes"],
        mesh_tets=minfo["tets"],
        mesh_seconds=minfo["seconds"],
        arc_radius_m=radius,
        magnet_shift_y_m=float(magnets[0].centre[1] - cfg.magnets[0].centre[1]),
    )
    return {k: v for k, v in info.items() if not isinstance(v, list | np.ndarray)}
