"""TEAM Problem 20: the force on the pole as every mesh size is scaled together.

    python scripts/team20_mesh_study.py --scales 1.4 1.0 0.7 0.5 --out results/team20_mesh.csv

Prints one row per (mesh, excitation): nodes, tetrahedra, ampere-turns, both forces (N,
the size of the downward pull on the whole pole), the measurement and the eggshell
force's error (%), and the CPU and wall seconds of the solve (CPU: ``time.process_time``
of this process; wall is inflated when the machine is shared). The CSV has the same
columns. Sizes at scale 1: fem.benchmarks.team20.team20_mesh's defaults. ``--order 2``
solves with P2 elements (an ``order`` column says which). ``--box-scale k`` scales the
air box (its half width and its extent below and above the yoke's mid-height, z = 75 mm)
by k, h_far unchanged (a ``box_scale`` column says which); ``--h-gap-mm`` refines the gap
alone.

    python scripts/team20_mesh_study.py --from-csv results/team20_mesh.csv

re-reads a finished study and prints, per excitation and method, the observed order p
of convergence in h from the three finest meshes and the Richardson estimate of the
converged force, F∞ = F₁ + (F₁ − F₂) / ((h₂/h₁)^p − 1) (an estimate, not a measurement).
With ``--markdown`` it prints instead the table of docs/fem-verification.md: the eggshell
force per mesh against the mean of the published readings (a test checks that the docs
hold exactly this table for the shipped CSV, docs/data/team20_mesh_study_p2.csv).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import time
from pathlib import Path

from fem.benchmarks.team20 import MEASURED_FORCE_N, Team20Geometry, team20_mesh, team20_solve
from pipeline.config.io import write_text

COLUMNS = [
    "order",
    "scale",
    "h_gap_mm",
    "box_scale",
    "nodes",
    "tets",
    "ampere_turns",
    "force_eggshell_N",
    "force_surface_N",
    "measured_N",
    "error_eggshell_pct",
    "error_surface_pct",
    "newton_iterations",
    "cpu_s",
    "wall_s",
    "mesh_cpu_s",
]


def readings_mean() -> dict:
    """The mean of the published readings of the measured force, N, by ampere-turns
    (``fem/data/team20_force_readings.csv``)."""
    from fem.materials import DATA_DIR

    with open(DATA_DIR / "team20_force_readings.csv") as fh:
        rows = list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))
    return {a: sum(float(r[f"AT{a}_N"]) for r in rows) / len(rows) for a in MEASURED_FORCE_N}


def markdown(path: Path) -> str:
    """One row per (order, mesh): h_gap, unknowns, the eggshell force and its error against
    the readings' mean at each excitation, and the CPU seconds of the slowest excitation."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    mean = readings_mean()
    ats = sorted({int(float(r["ampere_turns"])) for r in rows})
    out = ["| order | scale | h_gap mm | nodes | " + " | ".join(f"{a} AT" for a in ats)
           + " | CPU s (max) |", "|---|---|---|---|" + "---|" * len(ats) + "---|"]
    out[0] = out[0].replace("| h_gap mm |", "| h_gap mm | box × |")
    out[1] += "---|"

    def key(r):
        return (r.get("order", "1"), float(r["scale"]), float(r["h_gap_mm"]),
                float(r.get("box_scale") or 1))

    for k in sorted({key(r) for r in rows}, key=lambda k: (k[0], -k[1], -k[2], k[3])):
        sel = {int(float(r["ampere_turns"])): r for r in rows if key(r) == k}
        r0 = next(iter(sel.values()))
        cells = [f"{float(sel[a]['force_eggshell_N']):.3f} "
                 f"({100 * (float(sel[a]['force_eggshell_N']) / mean[a] - 1):+.1f} %)"
                 if a in sel else "" for a in ats]
        cpu = max(float(r["cpu_s"]) for r in sel.values())
        out.append(f"| P{k[0]} | {k[1]:g} | {r0['h_gap_mm']} | {k[3]:g} | {r0['nodes']} | "
                   + " | ".join(cells) + f" | {cpu:.1f} |")
    return "\n".join(out)


def extrapolate(path: Path) -> None:
    """Observed order and Richardson estimate from the three finest meshes (module doc)."""
    from fem.benchmarks.convergence import richardson

    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    print("ampere_turns method h_mm(3 finest) F_N(3 finest) order_p F_inf_N measured_N err_inf_pct")
    for at, order in sorted({(float(r["ampere_turns"]), r.get("order", "1")) for r in rows}):
        # the series of every size scaled together, in the problem's box
        sel = sorted((r for r in rows if float(r["ampere_turns"]) == at
                      and r.get("order", "1") == order and float(r.get("box_scale") or 1) == 1
                      and abs(float(r["h_gap_mm"]) - 0.5 * float(r["scale"])) < 1e-6),
                     key=lambda r: float(r["h_gap_mm"]))[:3]
        if len(sel) < 3:
            continue
        h = [float(r["h_gap_mm"]) for r in sel]
        for method in ("eggshell", "surface"):
            f = [float(r[f"force_{method}_N"]) for r in sel]
            est = richardson(h, f)
            if est is None:
                print(f"P{order}", at, method, h, f, "no monotone convergence")
                continue
            p, f_inf = est
            meas = sel[0]["measured_N"]
            err = "" if not meas else f"{100 * (f_inf / float(meas) - 1):.2f}"
            print(f"P{order}", at, method, h, f, f"{p:.2f}", f"{f_inf:.3f}", meas, err)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-csv", type=Path, default=None)
    ap.add_argument("--markdown", action="store_true", help="with --from-csv: the docs' table")
    ap.add_argument("--scales", type=float, nargs="+", default=[1.4, 1.0, 0.7, 0.5])
    ap.add_argument("--h-gap-mm", type=float, nargs="+", default=None,
                    help="local refinement: these gap sizes (mm), the other sizes at the "
                         "first --scales value")
    ap.add_argument("--ampere-turns", type=float, nargs="+", default=[1000, 3000, 4500, 5000])
    ap.add_argument("--order", type=int, default=1, choices=(1, 2))
    ap.add_argument("--box-scale", type=float, nargs="+", default=[1.0],
                    help="air-box factors (each a mesh of its own, with every --scales / "
                         "--h-gap-mm entry)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.from_csv is not None:
        print(markdown(args.from_csv)) if args.markdown else extrapolate(args.from_csv)
        return
    rows = []
    print(" ".join(COLUMNS), flush=True)
    if args.h_gap_mm:
        s0 = args.scales[0]
        specs = [(s0, dict(h_gap=h * 1e-3 / s0)) for h in args.h_gap_mm]
    else:
        specs = [(s, {}) for s in args.scales]
    g0 = Team20Geometry()
    mid = 0.5 * g0.yoke_height
    specs = [(s, kw, k) for s, kw in specs for k in args.box_scale]
    for s, kw, k in specs:
        if not k >= 1:
            raise SystemExit(f"--box-scale {k}: must be >= 1 (the box must hold the yoke)")
        geo = dataclasses.replace(g0, box_half=k * g0.box_half,
                                  box_z=tuple(mid + k * (z - mid) for z in g0.box_z))
        c0 = time.process_time()
        tm = team20_mesh(scale=s, geometry=geo, **kw)
        mesh_cpu = time.process_time() - c0
        for r in team20_solve(tm, args.ampere_turns, order=args.order):
            meas = MEASURED_FORCE_N.get(int(round(r.ampere_turns)))
            fe, fs = -r.fz_eggshell, -r.fz_surface
            row = dict(
                order=args.order,
                scale=s,
                h_gap_mm=round(tm.sizes["h_gap"] * 1e3, 4),
                box_scale=k,
                nodes=tm.nodes,
                tets=tm.tets,
                ampere_turns=r.ampere_turns,
                force_eggshell_N=round(fe, 4),
                force_surface_N=round(fs, 4),
                measured_N=meas,
                error_eggshell_pct=None if meas is None else round(100 * (fe / meas - 1), 2),
                error_surface_pct=None if meas is None else round(100 * (fs / meas - 1), 2),
                newton_iterations=r.newton_iterations,
                cpu_s=round(r.cpu_seconds, 1),
                wall_s=round(r.seconds, 1),
                mesh_cpu_s=round(mesh_cpu, 1),
            )
            rows.append(row)
            print(" ".join(str(row[c]) for c in COLUMNS), flush=True)
    if args.out is not None:
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, COLUMNS)
        w.writeheader()
        w.writerows(rows)
        write_text(args.out, buf.getvalue())  # atomic, the pipeline's writer


if __name__ == "__main__":
    main()
