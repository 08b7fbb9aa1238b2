"""TEAM Problem 13: Table 1's section averages as the gap's and the steel's element sizes
and the elements' order change.

    python scripts/team13_mesh_study.py --sizes 0.5,1.6 0.35,1.6 0.25,1.6 --out study.csv

Each ``--sizes`` entry is
``h_gap_mm,h_steel_mm[,gap_margin_mm[,order[,h_far_mm[,h_steel_gap_mm]]]]`` (order 1: P1,
2: P2; the other sizes: fem.benchmarks.team13.team13_mesh's defaults; the margin
defaults to 2 mm, h_far to 40 mm, h_steel_gap — the steel's size within 20 mm of the
gaps — to h_steel). Prints and writes one row per (mesh, order, excitation): the sizes,
the order, nodes, tetrahedra, unknowns, ampere-turns, the mean signed, mean absolute
and worst absolute error (%) over the 23 sections other than 7 and 8 against the mean of
the two specimens (the project's rule, (measured − FE)/measured: negative = FE high;
1000 AT only) and the worst section's position, B at positions 1, 12 and 25 (T), Newton
iterations, CPU and wall seconds of the solve (wall is inflated on a shared machine) and
of the mesh, and the CPU seconds of the set-up the excitations share (the coil's field
on the steel's surface, the assembly; on the first excitation's row). ``--sections-out``
also writes every section's B (the layer's and the plane section's, T) and error per row.

    python scripts/team13_mesh_study.py --from-csv study.csv

re-reads a finished study and prints, for each series of meshes with one h_steel (and
one order), the observed order in h_gap and Richardson's estimate
(:func:`fem.benchmarks.convergence.richardson`) of B at positions 1, 12 and 25 and of the
mean signed error, from the three finest meshes; and for each *family* (one order, one
margin, h_steel/h_gap and h_far/h_gap fixed: every size scaled together) the same in
h_gap.
"""

from __future__ import annotations

import argparse
import csv
import io
import time
from pathlib import Path

import numpy as np

from fem.benchmarks.team13 import team13_mesh, team13_solve
from fem.benchmarks.team13_data import read_measured
from pipeline.config.io import write_text

MM = 1e-3
PROBES = (1, 12, 25)
TURNING = (7, 8)
COLUMNS = [
    "h_gap_mm", "h_steel_mm", "h_steel_gap_mm", "gap_margin_mm", "h_far_mm", "order", "nodes",
    "tets", "dofs", "ampere_turns", "mean_error_pct",
    "mean_abs_error_pct", "worst_abs_error_pct", "worst_position", *[f"B{k}_T" for k in PROBES],
    "newton_iterations", "cpu_s", "wall_s", "mesh_cpu_s", "setup_cpu_s",
]


def errors(sections: dict, rows: list[dict]) -> np.ndarray:
    """(measured − FE)/measured (%) against the specimens' mean, sections other than 7, 8."""
    out = []
    for r in rows:
        if r["position"] in TURNING:
            continue
        m = 0.5 * (r["measured_G052_T"] + r["measured_G047_T"])
        out.append(100 * (m - sections[r["position"]]) / m)
    return np.asarray(out)


def markdown(path: Path) -> str:
    """The study as the Markdown table docs/fem-verification.md shows (a test checks that
    the docs hold exactly this table for the shipped CSV)."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    out = ["| order | h_gap mm | h_steel mm | h_steel near gaps mm | gap box margin mm "
           "| h_far mm | nodes | tets | unknowns | AT | mean error % | mean abs % "
           "| worst abs % | worst at | B1 T | B12 T | B25 T | Newton | CPU s |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        def num(k, r=r):
            return "" if r[k] in ("", "nan") else r[k]
        out.append("| " + " | ".join([f"P{r['order']}", r["h_gap_mm"], r["h_steel_mm"],
                                       r["h_steel_gap_mm"], r["gap_margin_mm"], r["h_far_mm"],
                                       r["nodes"], r["tets"], r["dofs"], r["ampere_turns"],
                                       num("mean_error_pct"), num("mean_abs_error_pct"),
                                       num("worst_abs_error_pct"), num("worst_position"),
                                       r["B1_T"], r["B12_T"],
                                       r["B25_T"], r["newton_iterations"], r["cpu_s"]]) + " |")
    return "\n".join(out)


def air_line_markdown(run_json: Path, air_csv: Path) -> tuple[str, float]:
    """Table 2 at 3000 AT from a saved run (``docs/data/team13_run_h035.json``: the
    :func:`team13_solve` record of the study's 0.35 mm mesh) against the Hall-probe line:
    the Markdown table and the mean (FE − measured)/measured (%)."""
    import json

    rec = json.loads(run_json.read_text())
    r3 = next(r for r in rec["results"] if r["at"] == 3000)
    with open(air_csv) as fh:
        air = list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))
    xs = [a["x_mm"] for a in air]
    fe = [1e3 * r3["air"][str(int(float(x)))] for x in xs]
    me = [1e3 * float(a["measured_3000AT_T"]) for a in air]
    err = [100 * (f / m - 1) for f, m in zip(fe, me, strict=True)]
    out = ["| x mm | " + " | ".join(str(int(float(x))) for x in xs) + " |",
           "|---|" + "---|" * len(xs),
           "| FE mT | " + " | ".join(f"{v:.1f}" for v in fe) + " |",
           "| measured mT | " + " | ".join(f"{v:.1f}" for v in me) + " |",
           "| FE − measured | " + " | ".join(f"{v:+.0f} %" for v in err) + " |"]
    return "\n".join(out), float(np.mean(err))


def series(rows: list[dict]) -> dict:
    """The study's 1000 AT rows in series of three or more meshes, finest first: keyed
    ("gap", order, h_steel, margin, h_far, h_steel_gap) for h_gap alone refined, and
    ("family", order, margin, h_steel/h_gap, h_far/h_gap, h_steel_gap/h_gap) for every size
    scaled together."""
    rows = [r for r in rows if float(r["ampere_turns"]) == 1000]
    out: dict = {}
    for r in rows:
        hg = float(r["h_gap_mm"])
        for key in (("gap", r["order"], r["h_steel_mm"], r["gap_margin_mm"], r["h_far_mm"],
                     r["h_steel_gap_mm"]),
                    ("family", r["order"], r["gap_margin_mm"],
                     round(float(r["h_steel_mm"]) / hg, 6), round(float(r["h_far_mm"]) / hg, 6),
                     round(float(r["h_steel_gap_mm"]) / hg, 6))):
            out.setdefault(key, []).append(r)
    return {k: sorted(v, key=lambda r: float(r["h_gap_mm"])) for k, v in out.items()
            if len({r["h_gap_mm"] for r in v}) >= 3}


def extrapolate(path: Path) -> None:
    from fem.benchmarks.convergence import richardson

    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    for key, sel in series(rows).items():
        sel = sel[:3]
        h = [float(r["h_gap_mm"]) for r in sel]
        for q in [f"B{k}_T" for k in PROBES] + ["mean_error_pct"]:
            f = [float(r[q]) for r in sel]
            est = richardson(h, f)
            txt = "no monotone convergence" if est is None else f"p {est[0]:.2f} limit {est[1]:.4f}"
            print(f"{key}, h_gap {h}: {q} {f} -> {txt}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-csv", type=Path, default=None)
    ap.add_argument("--markdown", action="store_true", help="with --from-csv: the docs' table")
    ap.add_argument("--sizes", nargs="+", default=["0.5,1.6", "0.35,1.6", "0.25,1.6"])
    ap.add_argument("--ampere-turns", type=float, nargs="+", default=[1000])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--sections-out", type=Path, default=None,
                    help="every section's B (T) and error (%%) per row, long format")
    args = ap.parse_args(argv)
    if args.from_csv is not None:
        print(markdown(args.from_csv)) if args.markdown else extrapolate(args.from_csv)
        return
    measured = read_measured()
    out, per_section = [], []
    print(" ".join(COLUMNS), flush=True)
    kept = [r["position"] for r in measured if r["position"] not in TURNING]
    for spec in args.sizes:
        vals = [float(v) for v in spec.split(",")]
        if not 2 <= len(vals) <= 6:
            raise SystemExit(f"--sizes {spec!r}: need 2 to 6 comma-separated numbers")
        hg, hs, margin, order, hf, hsg = (vals + [2.0, 1, 40.0, vals[1]][len(vals) - 2:])[:6]
        order = int(order)
        c0 = time.process_time()
        tm = team13_mesh(h_gap=hg * MM, h_steel=hs * MM, h_far=hf * MM, gap_margin=margin * MM,
                         h_steel_gap=hsg * MM)
        mesh_cpu = time.process_time() - c0
        for r in team13_solve(tm, measured, args.ampere_turns, order=order,
                              plane_sections=args.sections_out is not None):
            e = errors(r.sections, measured) if r.ampere_turns == 1000 else np.array([np.nan])
            worst = kept[int(np.argmax(np.abs(e)))] if r.ampere_turns == 1000 else ""
            row = dict(h_gap_mm=hg, h_steel_mm=hs, h_steel_gap_mm=hsg, gap_margin_mm=margin,
                       h_far_mm=hf, order=order, nodes=tm.nodes, tets=tm.tets,
                       dofs=tm.unknowns(order),
                       ampere_turns=r.ampere_turns, mean_error_pct=round(float(e.mean()), 3),
                       mean_abs_error_pct=round(float(np.abs(e).mean()), 3),
                       worst_abs_error_pct=round(float(np.abs(e).max()), 3),
                       worst_position=worst,
                       **{f"B{k}_T": round(r.sections[k], 5) for k in PROBES},
                       newton_iterations=r.newton_iterations, cpu_s=round(r.cpu_seconds, 1),
                       wall_s=round(r.seconds, 1), mesh_cpu_s=round(mesh_cpu, 1),
                       setup_cpu_s=round(r.setup_cpu_seconds, 1))
            out.append(row)
            print(" ".join(str(row[c]) for c in COLUMNS), flush=True)
            for m in measured if args.sections_out is not None else ():
                mean = 0.5 * (m["measured_G052_T"] + m["measured_G047_T"])
                b = r.sections[m["position"]]
                per_section.append(dict(**{c: row[c] for c in COLUMNS[:6]},
                                        ampere_turns=r.ampere_turns, position=m["position"],
                                        part=m["part"], coord_mm=m["coord_mm"], B_T=round(b, 5),
                                        error_pct=round(100 * (mean - b) / mean, 3)
                                        if r.ampere_turns == 1000 else "",
                                        B_plane_T=round(r.plane_sections[m["position"]], 5)))
            # after every row: a long study loses nothing
            for path, rows in ((args.out, out), (args.sections_out, per_section)):
                if path is not None:
                    buf = io.StringIO(newline="")
                    w = csv.DictWriter(buf, list(rows[0]))
                    w.writeheader()
                    w.writerows(rows)
                    write_text(path, buf.getvalue())  # atomic, the pipeline's writer


if __name__ == "__main__":
    main()
