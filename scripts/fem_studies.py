"""FE verification studies recorded in docs/fem-verification.md.

  refine   mesh refinement (elements across the needle, with the size growth scaled)
  box      air-box margin and far-field condition
  bh       the B-H assumption (chi0, Js) and a linear mu_r
  fig7     the Fig. 7 picture from a sweep's load files (after bench/bench_fem.py --out DIR)
  aircheck the §3.3 in-air check: q(s), stage-2 point loads and the cantilever deflection

Usage: PYTHONPATH=. python scripts/fem_studies.py STUDY [--out DIR]
Prints a Markdown table; figures go to docs/img/fem-*.png.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fem import NeedleArc, arc_radius, mesh_geometry  # noqa: E402
from fem.study import NeedleStudy  # noqa: E402
from pipeline import fem_stage, paths  # noqa: E402
from pipeline.config import load_config  # noqa: E402

IMG = Path(__file__).resolve().parent.parent / "docs" / "img"


def point_loads(s, q, ds, depth):
    """Stage-1 F (moment / L) and a stage-2 split (last negative run = tip region): F1, X1, F2."""
    f = q * ds
    m0 = float(np.sum(f * s))
    neg = np.flatnonzero(f < 0)
    out = {"F_mN": m0 / depth * 1e3}
    if neg.size and neg[-1] == len(f) - 1:
        i0 = neg[-1]
        while i0 > 0 and f[i0 - 1] < 0:
            i0 -= 1
        f2 = float(np.sum(f[i0:] * s[i0:])) / depth
        k = 1 + int(np.argmax(q[1:i0])) if i0 > 1 else 0  # skip the base bin (base point)
        x1 = float(s[k])
        f1 = float(np.sum(f[:i0] * s[:i0])) / x1 if x1 > 0 else float("nan")
        out.update(F1_mN=f1 * 1e3, X1_mm=x1 * 1e3, F2_mN=f2 * 1e3)
    return out


def run_case(cfg, diameter, depths, fem, tmp, magnets=None):
    case = next(c for c in cfg.cases if abs(c.diameter - diameter) < 1e-9)
    nd = NeedleArc(
        diameter, arc_radius(cfg.sweep.arc_length, case.arc_tip_deflection), -1, tuple(depths)
    )
    mesh = Path(tmp) / f"m{time.perf_counter_ns()}.msh"
    magnets = magnets or cfg.magnets
    info = mesh_geometry(tuple(magnets), nd, fem, mesh)
    study = NeedleStudy(mesh, tuple(magnets), nd, fem)
    rows = []
    for k in range(len(depths)):
        sol = study.solve_cut(k)
        r = study.loads(k, sol)
        s, ds, cols = r.table()
        rows.append((r, point_loads(s, cols["q_N_per_m"], ds, r.depth)))
    mesh.unlink()
    return info, study, rows


def fmt(r, pl):
    i = r.info
    extra = " ".join(f"{k}={v:.2f}" for k, v in pl.items())
    return (
        f"L={i['depth_mm']:.0f} F={i['total_force_N'] * 1e3:.2f} mN "
        f"(egg {i['total_force_eggshell_N'] * 1e3:.2f}) "
        f"M0={i['base_moment_Nm'] * 1e6:.1f} uNm (egg {i['base_moment_eggshell_Nm'] * 1e6:.1f}) "
        f"tip={r.tip_point * 1e3:.2f} mN newton={i['newton_iterations']} {extra}"
    )


def study_refine(cfg, tmp):
    base = cfg.fem
    for n in (2.0, 3.0, 4.0, 5.0):
        fem = dataclasses.replace(
            base, needle_cells_across=n, size_growth=base.size_growth * 4.0 / n
        )
        t0 = time.perf_counter()
        info, _, rows = run_case(cfg, 3.8e-4, (0.03, 0.09, 0.15), fem, tmp)
        print(
            f"## cells across {n:g} (growth {fem.size_growth:.2f}): {info['nodes']} nodes, "
            f"{info['tets']} tets, {time.perf_counter() - t0:.0f} s",
            flush=True,
        )
        for r, pl in rows:
            print("  " + fmt(r, pl), flush=True)


def study_box(cfg, tmp):
    for margin, ff in (
        (0.03, "robin"),
        (0.05, "robin"),
        (0.08, "robin"),
        (0.05, "dirichlet"),
        (0.05, "neumann"),
        (0.08, "dirichlet"),
    ):
        fem = dataclasses.replace(cfg.fem, air_margin=margin, far_field=ff)
        _, _, rows = run_case(cfg, 3.8e-4, (0.03, 0.09), fem, tmp)
        print(f"## margin {margin * 1e3:.0f} mm, {ff}", flush=True)
        for r, pl in rows:
            print("  " + fmt(r, pl), flush=True)
    fem = dataclasses.replace(cfg.fem, formulation="total")
    _, _, rows = run_case(cfg, 3.8e-4, (0.03, 0.09), fem, tmp)
    print("## total potential (magnet field from the FE), margin 50 mm, robin", flush=True)
    for r, pl in rows:
        print("  " + fmt(r, pl), flush=True)


def study_bh(cfg, tmp):
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from fem_make_bh_curve import langevin_curve

    variants = [("shipped (Js 2.0 T, chi0 100)", {})]
    for js, chi0 in ((2.0, 50.0), (2.0, 300.0), (1.9, 100.0), (2.1, 100.0)):
        h, b = langevin_curve(js, chi0)
        f = Path(tmp) / f"bh_{js}_{chi0}.csv"
        f.write_text(
            "H_A_per_m,B_T\n" + "\n".join(f"{x:.10g},{y:.10g}" for x, y in zip(h, b, strict=True))
        )
        variants.append((f"Js {js} T, chi0 {chi0:g}", {"bh_curve": str(f)}))
    variants.append(("linear mu_r 100", {"linear_mur": 100.0}))
    for name, change in variants:
        fem = dataclasses.replace(cfg.fem, **change)
        try:
            _, _, rows = run_case(cfg, 3.8e-4, (0.03, 0.09), fem, tmp)
        except RuntimeError as exc:
            print(f"## {name}: {exc}", flush=True)
            continue
        print(f"## {name}", flush=True)
        for r, pl in rows:
            print("  " + fmt(r, pl), flush=True)


def study_fig7(forces_dir: Path, depths=(30, 50, 70, 90, 120, 150)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [2, 1]})
    for L in depths:
        table = forces_dir / f"{paths.depth_tag(L * 1e-3)}.csv"
        d = np.genfromtxt(table, delimiter=",", names=True)
        (line,) = ax.plot(d["s_mm"], d["q_distributed_N_per_m"], lw=1, label=f"L = {L} mm")
        tip = d["tip_point_N"][-1]
        ax.annotate(
            "",
            xy=(L, 0),
            xytext=(L, -tip * 1e3 / 5),
            arrowprops={"color": line.get_color(), "width": 1.5},
        )
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("s, arc length from the base (mm)")
    ax.set_ylabel("q (N/m = mN/mm), + toward the magnet")
    ax.set_title("0.38 mm: q - dm/ds; arrows: tip point load (1 mm = 5 mN)", fontsize=9)
    ax.legend(fontsize=8)
    rows = []
    for f in sorted(forces_dir.glob("L*.csv")):
        d = np.genfromtxt(f, delimiter=",", names=True)
        L = int(f.stem[1:])
        rows.append((L, d["tip_point_N"][-1] * 1e3, np.sum(d["q_N_per_m"] * d["ds_mm"])))
        print(f"L={L}: tip point {rows[-1][1]:.2f} mN, total {rows[-1][2]:.2f} mN")
    rows = np.array(rows)
    bx.plot(rows[:, 0], rows[:, 1], "o-", ms=3, label="tip point load")
    bx.plot(rows[:, 0], rows[:, 2], "s-", ms=3, label="total transverse force")
    bx.axhline(0, color="k", lw=0.5)
    bx.set_xlabel("insertion depth L (mm)")
    bx.set_ylabel("mN")
    bx.legend(fontsize=8)
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    fig.savefig(IMG / "fem-fig7.png", dpi=120)


def study_aircheck(cfg, tmp):
    import math

    ac = cfg.air_check
    out = Path(tmp) / "air.csv"
    info = fem_stage.air_check_load(
        fem_stage.near_face_air_check(ac, cfg.magnets), cfg.magnets, cfg.fem, out
    )
    d = np.genfromtxt(out, delimiter=",", names=True)
    s, q, ds = d["s_mm"] * 1e-3, d["q_N_per_m"], d["ds_mm"] * 1e-3
    pl = point_loads(s, q, ds, ac.length)
    E = 190e9  # paper §3 (spring steel); the pipeline's model stage uses cfg.model
    EI = E * math.pi * ac.diameter**4 / 64
    L = ac.length
    w = sum(f * a**2 * (3 * L - a) / (6 * EI) for f, a in zip(q * ds, s, strict=True))
    print(
        f"air check: {info['mesh_nodes']} nodes, newton {info['newton_iterations']}, "
        f"F {info['total_force_N'] * 1e3:.2f} mN (egg {info['total_force_eggshell_N'] * 1e3:.2f}), "
        f"M0 {info['base_moment_Nm'] * 1e6:.1f} uNm, tip point {info['tip_point_N'] * 1e3:.2f} mN"
    )
    print(
        f"  point loads {pl}; cantilever tip deflection of the distributed load (E=190 GPa): "
        f"{w * 1e3:.2f} mm (measured {ac.measured * 1e3:.1f} mm)"
    )
    if "F1_mN" in pl:
        w2 = sum(
            f * 1e-3 * a**2 * (3 * L - a) / (6 * EI)
            for f, a in ((pl["F1_mN"], pl["X1_mm"] * 1e-3), (pl["F2_mN"], L))
        )
        print(f"  from F1, X1, F2: {w2 * 1e3:.2f} mm")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("study", choices=("refine", "box", "bh", "fig7", "aircheck"))
    ap.add_argument("--config", type=Path, default=Path("configs/paper.toml"))
    ap.add_argument("--forces", type=Path, default=None, help="fig7: folder of L*.csv")
    args = ap.parse_args()
    cfg = load_config(args.config)
    with tempfile.TemporaryDirectory() as tmp:
        if args.study == "refine":
            study_refine(cfg, tmp)
        elif args.study == "box":
            study_box(cfg, tmp)
        elif args.study == "bh":
            study_bh(cfg, tmp)
        elif args.study == "fig7":
            study_fig7(args.forces)
        else:
            study_aircheck(cfg, tmp)


if __name__ == "__main__":
    main()
