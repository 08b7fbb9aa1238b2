"""Benchmark: the thin-wire solver against the 3-D FE on the default case, side by side.

Runs both solvers itself, diameter by diameter (FE: mesh + sweep; wire: set-up + sweep),
on every depth of the config, and writes

* ``results/bench/fe_vs_wire.json``: ``fe_seconds_per_depth``, ``wire_seconds_per_depth``
  (wall time of the whole per-diameter run over its depths, set-up and mesh included),
  ``speedup``, and the largest differences over all depths: ``max_base_moment_diff_pct``
  (of the FE's base moment), ``max_section_moment_diff_pct`` (section moments at 10
  stations, of the largest FE section moment of that depth), ``max_tip_load_diff_mN``
  (tip point load), ``switch_depths_fe_mm`` / ``switch_depths_wire_mm`` (per diameter,
  from the pipeline's reduction);
* ``results/bench/fe_vs_wire_depths.csv``: the same figures per depth;
* ``results/bench/fe_vs_wire_q.png``: q(s) of both solvers at 30, 90 and 150 mm (0.38 mm)
  and the tip point load against depth;
* the load tables of both solvers under ``results/bench/fe_vs_wire/{fe,wire}/d*/``.

Usage: PYTHONPATH=. python bench/bench_wire.py [--config configs/paper.toml] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from fem.loads import section_shear_moment
from pipeline import fem_stage, paths, stages
from pipeline.config import load_config
from pipeline.io import read_columns, write_csv, write_json
from pipeline.plotting import DOUBLE, save, subplots

#: Section-moment stations per depth (the base and 9 more, equally spaced).
STATIONS = 10
#: Depths of the q(s) plot (mm).
PLOT_DEPTHS_MM = (30.0, 90.0, 150.0)


def section_moments(path: Path, depth: float) -> tuple[np.ndarray, float]:
    """Section moments (N·m) at the stations of one load table, and its tip point load (N)."""
    t = read_columns(path, ("s_mm", "ds_mm", "q_N_per_m", "tip_point_N"))
    cuts = np.linspace(0.0, depth, STATIONS + 1)[:-1]
    # q·ds as the load of each (non-uniform) bin: the section moments are exact sums.
    _, M = section_shear_moment(t["s_mm"] * 1e-3, t["q_N_per_m"] * t["ds_mm"] * 1e-3, 1.0, 0.0,
                                depth, cuts)
    return M, float(t["tip_point_N"][-1])


def run(cfg, case, solver: str, out: Path) -> float:
    """Sweep one diameter with ``solver`` into ``out``/forces; wall seconds (mesh included)."""
    # No VTU fields (the wire solver writes none): both time the loads alone.
    fem = dataclasses.replace(cfg.fem, solver=solver, vtu_depths=())
    tag = paths.diameter_tag(case.diameter)
    t0 = time.perf_counter()
    mesh = None
    if solver == "fe":
        mesh = out / "meshes" / f"{tag}.msh"
        fem_stage.build_mesh(cfg.magnets, fem, cfg.sweep, case, mesh)
    forces, fields = out / "forces" / tag, out / "fields" / tag
    fem_stage.sweep(cfg.magnets, fem, cfg.sweep, case, mesh, forces, fields)
    seconds = time.perf_counter() - t0
    stages.run_loads(cfg, out / "forces" / tag, out / "loads" / f"{tag}.csv")
    return seconds


def plot(cfg, out: Path, png: Path) -> None:
    """q(s) of both solvers at :data:`PLOT_DEPTHS_MM` (first case) and the tip point load
    of every case against depth."""
    case = cfg.cases[0]
    tag = paths.diameter_tag(case.diameter)
    swept = [round(d * 1e3, 6) for d in cfg.sweep.depths]
    shown = [d for d in PLOT_DEPTHS_MM if d in swept] or swept[-1:]
    fig, axes = subplots(2, 2, width=DOUBLE, aspect=0.62)
    panels = list(axes.ravel())
    for ax, depth in zip(panels, shown, strict=False):
        for solver, style, label in (("fe", "-", "FE"), ("wire", "--", "wire")):
            f = out / solver / "forces" / tag / f"{paths.depth_tag(depth * 1e-3)}.csv"
            t = read_columns(f, ("s_mm", "q_distributed_N_per_m", "tip_point_N"))
            tip = t["tip_point_N"][-1] * 1e3
            ax.plot(t["s_mm"], t["q_distributed_N_per_m"], style,
                    label=f"{label} (tip point load {tip:+.1f} mN)")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_title(f"{case.diameter * 1e3:.2f} mm needle at {depth:.0f} mm")
        ax.set_xlabel("arc length from the needle base $s$ (mm)")
        ax.set_ylabel("$q$ (N/m), + toward the magnet")
        ax.legend(loc="upper left")
    bx = panels[-1]
    depths = np.asarray(cfg.sweep.depths) * 1e3
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    for c, cs in zip(cfg.cases, colours, strict=False):
        tg = paths.diameter_tag(c.diameter)
        for solver, style in (("fe", "o-"), ("wire", "x--")):
            tips = [
                read_columns(out / solver / "forces" / tg / f"{paths.depth_tag(d * 1e-3)}.csv",
                             ("tip_point_N",))["tip_point_N"][-1] * 1e3
                for d in depths
            ]
            bx.plot(depths, tips, style, color=cs, label=f"{c.diameter * 1e3:.2f} mm, {solver}")
    bx.axhline(0, color="k", lw=0.6)
    bx.set_title("tip point load, every diameter")
    bx.set_xlabel("insertion depth (mm)")
    bx.set_ylabel("tip point load (mN)")
    bx.legend(ncols=2, loc="lower left")
    save(fig, png, pdf=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=paths.DEFAULT_CONFIG)
    ap.add_argument("--out", type=Path, default=paths.RESULTS / "bench")
    ap.add_argument("--plot-only", action="store_true", help="redraw from the tables in OUT")
    args = ap.parse_args()
    cfg = load_config(args.config)
    work = args.out / "fe_vs_wire"
    if args.plot_only:
        plot(cfg, work, args.out / "fe_vs_wire_q.png")
        return
    seconds = {"fe": 0.0, "wire": 0.0}
    for case in cfg.cases:
        for solver in ("fe", "wire"):
            s = run(cfg, case, solver, work / solver)
            seconds[solver] += s
            print(f"{paths.diameter_tag(case.diameter)} {solver}: {s:.1f} s", file=sys.stderr)
    n_depths = len(cfg.cases) * len(cfg.sweep.depths)
    rows, switch = [], {"fe": {}, "wire": {}}
    for case in cfg.cases:
        tag = paths.diameter_tag(case.diameter)
        for solver in ("fe", "wire"):
            sw = read_columns(work / solver / "loads" / f"{tag}.csv", ("depth_mm", "stage"))
            st2 = sw["depth_mm"][sw["stage"] == 2]
            switch[solver][paths.diameter_key(case.diameter)] = float(st2[0]) if st2.size else None
        for depth in cfg.sweep.depths:
            name = f"{paths.depth_tag(depth)}.csv"
            M_fe, tip_fe = section_moments(work / "fe" / "forces" / tag / name, depth)
            M_w, tip_w = section_moments(work / "wire" / "forces" / tag / name, depth)
            d_tip = abs(tip_w - tip_fe)
            rows.append(
                (
                    case.diameter * 1e3,
                    depth * 1e3,
                    M_fe[0] * 1e6,
                    M_w[0] * 1e6,
                    100 * abs(M_w[0] - M_fe[0]) / abs(M_fe[0]),
                    100 * np.max(np.abs(M_w - M_fe)) / np.max(np.abs(M_fe)),
                    tip_fe * 1e3,
                    tip_w * 1e3,
                    d_tip * 1e3,
                    int(d_tip <= 2e-3 or d_tip <= 0.05 * abs(tip_fe)),
                )
            )
    cols = (
        "diameter_mm", "depth_mm", "M0_fe_uNm", "M0_wire_uNm", "base_moment_diff_pct",
        "section_moment_diff_pct", "tip_fe_mN", "tip_wire_mN", "tip_diff_mN", "tip_within_target",
    )
    write_csv(args.out / "fe_vs_wire_depths.csv", cols, rows)
    r = np.array(rows, float)
    fe_pd, w_pd = seconds["fe"] / n_depths, seconds["wire"] / n_depths
    doc = {
        "fe_seconds_per_depth": round(fe_pd, 3),
        "wire_seconds_per_depth": round(w_pd, 4),
        "speedup": round(fe_pd / w_pd, 1),
        "max_base_moment_diff_pct": round(float(np.max(r[:, 4])), 2),
        "max_section_moment_diff_pct": round(float(np.max(r[:, 5])), 2),
        "max_tip_load_diff_mN": round(float(np.max(r[:, 8])), 2),
        "switch_depths_fe_mm": switch["fe"],
        "switch_depths_wire_mm": switch["wire"],
    }
    write_json(args.out / "fe_vs_wire.json", doc)
    plot(cfg, work, args.out / "fe_vs_wire_q.png")
    for k, v in doc.items():
        print(f"{k}: {v}")
    n_tip = int(np.sum(r[:, 9]))
    print(f"tip load within 2 mN or 5 %: {n_tip} of {len(rows)} depths")


if __name__ == "__main__":
    main()
