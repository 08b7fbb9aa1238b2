"""Predictive coupling: the FE needle takes the needle model's own shape at every depth.

In ``[coupling] mode = "measured_arc"`` (the paper's way) the magnetostatics is solved on a
circular arc through the *measured* active deflection. ``mode = "self_consistent"`` needs no
measurement: it iterates

1. start from the passive insertion: the model's centre line at every solved depth L_j
   (the shape the needle has *at* depth L_j, recorded during the insertion, not a cut of
   the final shape);
2. solve the magnetostatics on those centre lines (``[fem] solver``: the thin-wire solver
   or the 3-D FE, which meshes every depth's shape anew);
3. pass the loads to the model (fitted point loads or the distributed q(s), ``[loads]
   mode``) and rerun the insertion, recording the new shapes;
4. stop when the tip deflection at every solved depth moves less than ``tolerance``
   between the shape put in and the shape the model returns; otherwise relax,
   shape ← shape + ω·(new − shape), ω fixed or by Aitken's Δ² rule, and go to 2.

A centre line that reaches a magnet's solid is the physical outcome "snapped" (reported
with the history); no convergence within ``max_iterations`` is "not_converged" with its
history. Nothing is returned as a number that the loop did not converge to.

The model's coordinate x is taken as arc length (the beam is inextensible): the centre
line of a shape v(s) is y(s) = v(s), x(s) = ∫ √(1 − v′²) ds, so the tip deflection is the
model's and the length is the depth. This module is orchestration only: ``fem`` and
``needle`` do not import each other. SI units throughout.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

import needle
from fem import NeedleArc, NeedlePolyline, arc_radius
from fem.study import COLUMNS, DepthResult
from pipeline import paths
from pipeline.config import CouplingOptions
from pipeline.fits import fits_of_loads
from pipeline.reduce import depth_samples, reduce_sweep

__all__ = [
    "STATUSES",
    "CoupledResult",
    "CouplingOptions",
    "Iteration",
    "Solver",
    "arc_loads",
    "centre_line",
    "default_solver",
    "loads_actuation",
    "run_coupled",
]

STATUSES = ("converged", "snapped", "not_converged")

#: solver(needle, depth m) -> loads at that depth (fem.study.DepthResult); the needle is a
#: fem.NeedlePolyline (the coupled loop) or a fem.NeedleArc (the measured arc)
Solver = Callable[[NeedlePolyline | NeedleArc, float], DepthResult]


@dataclasses.dataclass(frozen=True)
class Iteration:
    """One pass of the loop. Iteration 0 is the passive insertion (no loads).

    depths : (k,) m — the solved depths; tip_deflection : (k,) m, signed (+y), the
    model's tip deflection at each (iteration 0: passive); change : (k,) m — |model
    output − shape put in| at each depth (NaN for iteration 0); relaxation : the ω applied
    to form the next shapes (NaN when none followed); final_tip : m, signed, at the
    model's full depth.
    """

    iteration: int
    depths: np.ndarray
    tip_deflection: np.ndarray
    change: np.ndarray
    relaxation: float
    final_tip: float


@dataclasses.dataclass(frozen=True)
class CoupledResult:
    """Outcome of the coupled loop for one diameter (SI units, +y toward the magnet).

    status : "converged" | "snapped" | "not_converged"; reason : one line on why it ended.
    tip_deflection : m, signed, at the model's depth — None unless converged.
    history : the iterations, 0 = passive. insertion : the last model run (None if the loop
    ended before one); passive : the passive run. centre_lines : the last shapes handed to
    the solver, one (k, 3) array per solved depth; loads : the loads solved on them.
    """

    diameter: float
    status: str
    reason: str
    tip_deflection: float | None
    history: tuple[Iteration, ...]
    insertion: needle.InsertionResult | None
    passive: needle.InsertionResult
    centre_lines: tuple[np.ndarray, ...]
    loads: tuple[DepthResult, ...]

    @property
    def iterations(self) -> int:
        """Model reruns done (iteration 0, the passive run, not counted)."""
        return len(self.history) - 1


# ------------------------------------------------------------------ shapes ---


def _grid(depth: float, step: float) -> np.ndarray:
    n = max(2, math.ceil(depth / step - 1e-9))
    return np.linspace(0.0, depth, n + 1)


def centre_line(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vertices (k, 3) m of the centre line of deflections ``v`` (m) at arc lengths ``s`` (m):
    y = v, x advanced by √(Δs² − Δv²) per segment, so every chord is as long as its Δs."""
    ds, dv = np.diff(s), np.diff(v)
    if np.any(np.abs(dv) >= ds):
        raise ValueError("coupling: the needle shape turns by more than 90 degrees")
    x = np.concatenate([[0.0], np.cumsum(np.sqrt(ds * ds - dv * dv))])
    return np.c_[x, v, np.zeros_like(x)]


def _contact_line(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The centre line, or, for a shape steeper than the small-deflection model allows,
    the model's own reading (x = s, y = v): good enough to see it reach a magnet."""
    try:
        return centre_line(s, v)
    except ValueError:
        return np.c_[s, v, np.zeros_like(s)]


def _sample(shapes: Sequence, grids: Sequence[np.ndarray]) -> list[np.ndarray]:
    return [np.asarray(sh(g), float) for sh, g in zip(shapes, grids, strict=True)]


def _contact(magnets, lines: Sequence[np.ndarray], diameter: float) -> str | None:
    """A one-line description of the first contact of a centre line with a magnet, or None."""
    for line in lines:
        pts = _densify(line, diameter)
        for i, m in enumerate(magnets):
            dist = m.distance_to(pts)
            k = int(np.argmin(dist))
            if dist[k] <= diameter / 2:
                x, y = pts[k, :2] * 1e3
                return f"magnets[{i}] reached at x = {x:.1f} mm, y = {y:.1f} mm"
    return None


def _densify(line: np.ndarray, diameter: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    n = np.maximum(1, np.ceil(seg / diameter).astype(int))
    parts = [line[i] + np.outer(np.arange(n[i]) / n[i], line[i + 1] - line[i])
             for i in range(len(seg))]
    return np.vstack(parts + [line[-1:]])


# ------------------------------------------------------------------- loads ---


def _table_columns(res: DepthResult) -> dict[str, np.ndarray]:
    """A DepthResult as the columns of its load file (file units)."""
    rows = np.asarray(res.rows(), float)
    return {name: rows[:, i] for i, name in enumerate(COLUMNS)}


def loads_actuation(cfg, case, results: Sequence[DepthResult], mode: str):
    """The needle-model actuation from the loads at the solved depths, as the file-based
    stages make it: reduced to point loads and fitted (``"point_loads"``), or the q(s)
    tables (``"distributed"``)."""
    from pipeline import model_stage

    if mode == "distributed":
        return model_stage.distributed_loads([(r.depth, _table_columns(r)) for r in results])
    pl, _ = reduce_sweep(depth_samples(results), cfg.loads.stage_moment_tol, cfg.loads.end_zone)
    doc = fits_of_loads(pl, case.diameter, cfg.loads)
    return needle.fits_from_document(doc, case.diameter, "coupling fits")


def _solve_all(solver: Solver, diameter: float, lines, depths) -> list[DepthResult]:
    return [
        solver(NeedlePolyline(diameter, tuple(map(tuple, line)), (float(L),)), float(L))
        for line, L in zip(lines, depths, strict=True)
    ]


def arc_loads(cfg, case, solver: Solver) -> list[DepthResult]:
    """Loads at every solved depth on the measured arc (``mode = "measured_arc"``), each
    depth a cut of the arc, through the same solver as the coupled loop."""
    if case.arc_tip_deflection is None:
        raise ValueError(
            f"cases.arc_tip_deflection_mm: needed for the measured arc of "
            f"{case.diameter * 1e3:g} mm")
    radius = arc_radius(cfg.sweep.arc_length, case.arc_tip_deflection,
                        "cases.arc_tip_deflection_mm")
    bend = -1 if cfg.sweep.arc_bend == "away" else 1
    return [solver(NeedleArc(case.diameter, radius, bend, (float(L),)), float(L))
            for L in cfg.sweep.depths]


# ------------------------------------------------------------------ solvers ---


def default_solver(cfg) -> Solver:
    """The solver of ``[fem] solver``: the thin-wire integral solver, or the 3-D FE with a
    new mesh per depth (slow: tens of seconds per depth, but independent of the wire)."""
    kind = getattr(cfg.fem, "solver", "fe")
    magnets = tuple(cfg.magnets)
    if kind == "wire":
        from fem import needle_material, wire
        from fem.sources import magnet_source

        # One source and one material for every shape (building them is most of the cost
        # of a wire solve); each shape needs its own field table along its centre line.
        field = magnet_source(magnets, tuple(cfg.fem.source_cells))
        material = needle_material(cfg.fem.bh_curve, cfg.fem.linear_mur)

        def solve_wire(line: NeedlePolyline | NeedleArc, depth: float) -> DepthResult:
            state = wire.prepare(magnets, line, cfg.fem, material, field)
            return wire.solve_depth(magnets, line, depth, cfg.fem, state=state)

        return solve_wire
    return fe_solver(magnets, cfg.fem)


def fe_solver(magnets, fem_settings) -> Solver:
    """One 3-D FE solve per (centre line, depth): mesh the line, solve, compute the loads."""
    from fem import mesh_geometry
    from fem.study import NeedleStudy

    def solve_fe(line: NeedlePolyline | NeedleArc, depth: float) -> DepthResult:
        cut = dataclasses.replace(line, cuts=(depth,))
        with tempfile.TemporaryDirectory(prefix="couple-fe-") as tmp:
            mesh = Path(tmp) / f"{paths.depth_tag(depth)}.msh"
            mesh_geometry(magnets, cut, fem_settings, mesh)
            study = NeedleStudy(mesh, magnets, cut, fem_settings)
            return study.loads(0, study.solve_cut(0))

    return solve_fe


# -------------------------------------------------------------------- loop ---


def _aitken(omega: float, r_prev: np.ndarray | None, r: np.ndarray, lo: float) -> float:
    """Aitken's Δ² relaxation factor (Irons–Tuck form), clipped to [lo, 1]."""
    if r_prev is None:
        return omega
    dr = r - r_prev
    den = float(dr @ dr)
    if den == 0.0:
        return omega
    return float(np.clip(-omega * float(r_prev @ dr) / den, lo, 1.0))


def run_coupled(
    cfg,
    solver: Solver | None = None,
    loads_mode: str | None = None,
    cases: Sequence | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[CoupledResult]:
    """The self-consistent loop for every case (or ``cases``) of ``cfg``.

    solver : loads on a centre line at a depth (default: :func:`default_solver`);
    loads_mode : "point_loads" | "distributed" (default ``cfg.loads.mode``);
    progress : called with one line per iteration. Returns one :class:`CoupledResult`
    per case, with its status and history (never a bare number).
    """
    solver = default_solver(cfg) if solver is None else solver
    mode = cfg.loads.mode if loads_mode is None else loads_mode
    return [
        _run_case(cfg, case, solver, mode, progress)
        for case in (cfg.cases if cases is None else cases)
    ]


def _run_case(cfg, case, solver: Solver, mode: str, progress) -> CoupledResult:
    opts, co = cfg.model, cfg.coupling
    depths = np.asarray(cfg.sweep.depths, float)
    if depths[-1] < opts.depth * (1 - 1e-9):
        raise ValueError(
            f"sweep.depths_mm: the deepest solved depth {depths[-1] * 1e3:g} mm must reach "
            f"model.depth_mm = {opts.depth * 1e3:g} for the coupled loop")
    grids = [_grid(L, co.centre_line_step) for L in depths]

    def insertion(actuation=None):
        return needle.simulate(case.diameter, case.insertion_force, cfg.tissue, opts,
                               actuation=actuation, bevel_sign=opts.bevel_sign,
                               record=tuple(depths))

    passive = insertion()
    state = _sample(passive.recorded, grids)
    nan = np.full(depths.size, math.nan)
    history = [Iteration(0, depths, np.array([v[-1] for v in state]), nan, math.nan,
                         float(passive.tip_deflection[-1]))]
    omega, r_prev = co.relaxation_factor, None
    if co.relaxation == "none":
        omega = 1.0
    last, loads, lines = None, [], [centre_line(g, v) for g, v in zip(grids, state, strict=True)]
    tag = f"d{case.diameter * 1e3:.2f}"

    def done(status: str, reason: str, tip: float | None = None) -> CoupledResult:
        return CoupledResult(case.diameter, status, reason, tip, tuple(history), last, passive,
                             tuple(lines), tuple(loads))

    for k in range(1, co.max_iterations + 1):
        hit = _contact(cfg.magnets, lines, case.diameter)
        if hit is not None:
            return done("snapped", f"iteration {k - 1}: the needle runs into the magnet ({hit})")
        try:
            loads = _solve_all(solver, case.diameter, lines, depths)
        except ValueError as exc:
            if type(exc).__name__ != "WireError":
                raise
            return done("not_converged", f"iteration {k}: the solver cannot take the shape "
                                         f"({exc})")
        last = insertion(loads_actuation(cfg, case, loads, mode))
        new = _sample(last.recorded, grids)
        tips = np.array([v[-1] for v in new])
        change = np.abs(tips - np.array([v[-1] for v in state]))
        converged = float(np.max(change)) < co.tolerance
        r = np.concatenate([n - s for n, s in zip(new, state, strict=True)])
        if not converged and co.relaxation == "aitken":
            omega = _aitken(omega, r_prev, r, co.min_relaxation)
        history.append(Iteration(k, depths, tips, change, math.nan if converged else omega,
                                 float(last.tip_deflection[-1])))
        if progress is not None:
            progress(f"{tag} {mode} iteration {k}: tip {tips[-1] * 1e3:+.3f} mm, "
                     f"max change {np.max(change) * 1e3:.3f} mm")
        if converged:
            return done("converged",
                        f"tip deflection moved < {co.tolerance * 1e3:g} mm at every depth "
                        f"in iteration {k}", float(last.tip_deflection[-1]))
        hit = _contact(cfg.magnets, [_contact_line(g, v) for g, v in zip(grids, new, strict=True)],
                       case.diameter)
        if hit is not None:
            history[-1] = dataclasses.replace(history[-1], relaxation=math.nan)  # none follows
            return done("snapped", f"iteration {k}: the model's needle runs into the magnet "
                                   f"({hit})")
        state = [s + omega * (n - s) for n, s in zip(new, state, strict=True)]
        r_prev = r
        try:
            lines = [centre_line(g, v) for g, v in zip(grids, state, strict=True)]
        except ValueError:
            history[-1] = dataclasses.replace(history[-1], relaxation=math.nan)
            return done("not_converged", f"iteration {k}: the next shape turns the needle by "
                                         "more than 90 degrees (beyond the beam model)")
    toward = np.array([h.final_tip for h in history[1:]])  # + is toward the magnet
    trend = ""
    if toward.size > 2 and np.all(np.diff(toward) > 0):
        trend = "; the tip moved toward the magnet in every iteration"
    return done("not_converged",
                f"tip deflection still moved {np.max(history[-1].change) * 1e3:.3g} mm after "
                f"{co.max_iterations} iterations{trend}")


# ----------------------------------------------------------------- outputs ---

COUPLING_COLUMNS = ("iteration", "diameter_mm", "depth_mm", "tip_deflection_mm", "change_mm")
COMPARISON_COLUMNS = (
    "variant",
    "diameter_mm",
    "active_model_mm",
    "active_exp_mm",
    "active_err_pct",
    "status",
    "iterations",
)
#: (name, coupling mode, loads mode) of the variants compared in comparison.csv.
VARIANTS = (
    ("measured_arc+point_loads", "measured_arc", "point_loads"),
    ("self_consistent+point_loads", "self_consistent", "point_loads"),
    ("self_consistent+distributed", "self_consistent", "distributed"),
)


def _measured_arc(cfg, solver: Solver, case) -> needle.InsertionResult | None:
    if case.arc_tip_deflection is None:
        return None
    act = loads_actuation(cfg, case, arc_loads(cfg, case, solver), "point_loads")
    return needle.simulate(case.diameter, case.insertion_force, cfg.tissue, cfg.model,
                           actuation=act, bevel_sign=cfg.model.bevel_sign)


def run_variants(cfg, solver: Solver | None = None, progress=None) -> dict:
    """Every variant of :data:`VARIANTS` for every case: ``{"measured_arc": [result or None
    per case], "point_loads": [CoupledResult], "distributed": [CoupledResult]}``."""
    solver = default_solver(cfg) if solver is None else solver
    out = {"measured_arc": [_measured_arc(cfg, solver, c) for c in cfg.cases]}
    for mode in ("point_loads", "distributed"):
        out[mode] = run_coupled(cfg, solver, mode, progress=progress)
    return out


def _bevel(cfg, v: float | None) -> float | None:
    """Signed +y (m) → mm in the bevel direction (as Table 1); None stays None."""
    return None if v is None else v * cfg.model.bevel_sign * 1e3


def _err(exp_mm: float | None, model_mm: float | None) -> float | None:
    """(experiment − model)/experiment · 100, as Table 1 (the model stage's rule)."""
    from pipeline.model_stage import _err as table1_err

    return table1_err(exp_mm, model_mm)


def comparison_rows(cfg, variants: dict) -> list[list]:
    rows = []
    for name, _, loads in VARIANTS:
        for k, case in enumerate(cfg.cases):
            exp = None if case.active_exp is None else case.active_exp * 1e3
            if loads == "point_loads" and name.startswith("measured"):
                res = variants["measured_arc"][k]
                model = None if res is None else _bevel(cfg, float(res.tip_deflection[-1]))
                status = "no_measurement" if res is None else "measured_arc"
                iters = None
            else:
                r = variants[loads][k]
                model, status, iters = _bevel(cfg, r.tip_deflection), r.status, r.iterations
            rows.append([name, case.diameter * 1e3, model, exp, _err(exp, model), status, iters])
    return rows


def coupling_rows(cfg, results: Sequence[CoupledResult]) -> list[list]:
    rows = []
    for r in results:
        for h in r.history:
            for L, tip, ch in zip(h.depths, h.tip_deflection, h.change, strict=True):
                rows.append([h.iteration, r.diameter * 1e3, L * 1e3, _bevel(cfg, float(tip)),
                             None if math.isnan(ch) else ch * 1e3])
    return rows


def table1_rows(cfg, results: Sequence[CoupledResult]) -> list[list]:
    """Table 1 (the model stage's columns) with the active column from the coupled loop:
    blank unless it converged."""
    rows = []
    for case, r in zip(cfg.cases, results, strict=True):
        pm = _bevel(cfg, float(r.passive.tip_deflection[-1]))
        am = _bevel(cfg, r.tip_deflection)
        pe = None if case.passive_exp is None else case.passive_exp * 1e3
        ae = None if case.active_exp is None else case.active_exp * 1e3
        rows.append([case.diameter * 1e3, case.insertion_force * 1e3, cfg.model.cut_angle,
                     pe, pm, _err(pe, pm), ae, am, _err(ae, am)])
    return rows


def _round(v: float, digits: int = 6) -> float:
    return float(f"{v:.{digits}g}")


def summary(cfg, variants: dict) -> dict:
    """What each coupled run did, for ``coupled.json`` (mm, no timings)."""
    out = {}
    for mode in ("point_loads", "distributed"):
        out[mode] = {
            f"{r.diameter * 1e3:.2f}": {
                "status": r.status,
                "reason": r.reason,
                "iterations": r.iterations,
                "active_model_mm": _bevel(cfg, r.tip_deflection),
                "final_tip_per_iteration_mm": [
                    _round(_bevel(cfg, h.final_tip)) for h in r.history
                ],
                "relaxation_per_iteration": [
                    None if math.isnan(h.relaxation) else _round(h.relaxation)
                    for h in r.history
                ],
            }
            for r in variants[mode]
        }
    return out


def write_coupled_outputs(cfg, out_dir: Path, solver: Solver | None = None,
                          progress=None) -> dict:
    """The coupled step: table1.csv, coupling.csv, comparison.csv, coupled.json and
    figures/coupling_iterations.png, figures/coupled_shapes.png in ``out_dir``.

    table1.csv and coupling.csv are the config's own variant (self-consistent with
    ``[loads] mode``); comparison.csv has all three of :data:`VARIANTS`. Everything is
    computed before anything is written. Returns the variants' results.
    """
    from pipeline.io import write_csv, write_json
    from pipeline.model_stage import TABLE1_COLUMNS
    from pipeline.stages import _significant

    out_dir = Path(out_dir)
    variants = run_variants(cfg, solver, progress)
    own = variants[cfg.loads.mode]
    table = table1_rows(cfg, own)
    hist = coupling_rows(cfg, own)
    comp = comparison_rows(cfg, variants)
    doc = _significant({"config_variant": f"self_consistent+{cfg.loads.mode}",
                        "tolerance_mm": cfg.coupling.tolerance * 1e3,
                        "runs": summary(cfg, variants)})
    write_csv(out_dir / "table1.csv", TABLE1_COLUMNS, table)
    write_csv(out_dir / "coupling.csv", COUPLING_COLUMNS, hist)
    write_csv(out_dir / "comparison.csv", COMPARISON_COLUMNS, comp)
    write_json(out_dir / "coupled.json", doc)
    _plot_iterations(cfg, variants, out_dir / "figures" / "coupling_iterations.png")
    _plot_shapes(cfg, variants, out_dir / "figures" / "coupled_shapes.png")
    return variants


_MARK = {"converged": "o", "snapped": "x", "not_converged": "s"}


def _plot_iterations(cfg, variants: dict, path: Path) -> None:
    from matplotlib.ticker import MaxNLocator

    from pipeline.plotting import SINGLE, save, subplots

    fig, ax = subplots(width=SINGLE, aspect=0.8)
    for k, case in enumerate(cfg.cases):
        for mode, ls in (("point_loads", "-"), ("distributed", "--")):
            r = variants[mode][k]
            it = [h.iteration for h in r.history]
            tip = [_bevel(cfg, h.final_tip) for h in r.history]
            label = f"{case.diameter * 1e3:.2f} mm, {mode.replace('_', ' ')}"
            ax.plot(it, tip, ls, color=f"C{k}", label=label)
            ax.plot(it[-1], tip[-1], _MARK[r.status], color=f"C{k}", mfc="none", ms=6)
        if case.active_exp is not None:
            ax.axhline(case.active_exp * 1e3, color=f"C{k}", lw=0.6, ls=":")
    for status, m in _MARK.items():
        ax.plot([], [], m, color="k", mfc="none", label=status.replace("_", " "))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("iteration (0 = passive)")
    ax.set_ylabel("tip deflection at full depth (mm, bevel side)")
    ax.set_title("self-consistent coupling (dotted: experiment)")
    ax.legend(fontsize=5.5)
    save(fig, path)


def _plot_shapes(cfg, variants: dict, path: Path) -> None:
    from matplotlib.patches import Rectangle

    from fem import magnets_bounding_box
    from pipeline.plotting import DOUBLE, save, subplots

    lo, hi = magnets_bounding_box(cfg.magnets)
    n = len(cfg.cases)
    fig, axes = subplots(1, n, width=DOUBLE, aspect=0.32, sharey=True, squeeze=False)
    for k, (ax, case) in enumerate(zip(axes[0], cfg.cases, strict=True)):
        passive = variants["point_loads"][k].passive
        curves = [("passive", passive, "k", "-")]
        if variants["measured_arc"][k] is not None:
            curves.append(("measured arc, point loads", variants["measured_arc"][k], "C0", "-"))
        for mode, color in (("point_loads", "C1"), ("distributed", "C2")):
            r = variants[mode][k]
            if r.insertion is not None:
                label = f"self-consistent, {mode.replace('_', ' ')} ({r.status.replace('_', ' ')})"
                curves.append((label, r.insertion, color, "--" if r.status != "converged" else "-"))
        for label, res, color, ls in curves:
            x, v = res.sample(151)
            ax.plot(x * 1e3, v * 1e3, ls, color=color, label=label)
        if case.active_exp is not None:
            ax.plot(cfg.model.depth * 1e3, cfg.model.bevel_sign * case.active_exp * 1e3, "o",
                    mfc="none", color="C0", label="active, experiment")
        for m in cfg.magnets:  # the magnets' x-y outline (bounding box)
            mlo, mhi = (b * 1e3 for b in m.bounding_box())
            ax.add_patch(Rectangle((mlo[0], mlo[1]), mhi[0] - mlo[0], mhi[1] - mlo[1],
                                   color="0.8", lw=0, zorder=0))
        ax.set_ylim(top=lo[1] * 1e3 + 12)
        ax.set_title(f"{case.diameter * 1e3:.2f} mm (grey: magnet)")
        ax.set_xlabel("x (mm)")
    axes[0][0].set_ylabel("v (mm, +y toward magnet)")
    axes[0][-1].legend(fontsize=5.5)
    save(fig, path)


def _base_moment(res: DepthResult) -> float:
    """Moment of the load about the base (N·m), tip point load included."""
    s, ds, cols = res.table()
    return float(np.sum(cols["q_N_per_m"] * ds * s))


def fe_check(cfg, out: Path, progress=None) -> dict:
    """Run the coupled loop's last centre lines (config's variant) through the 3-D FE once.

    For every diameter: the loads the solver of ``[fem] solver`` gave on the last shapes
    handed to it (at convergence: the fixed point) against the FE's on the same shapes, each
    fed to the model; writes ``out`` (JSON, mm) with the active tip deflections and their
    difference. Slow: one mesh and one nonlinear solve per depth.
    """
    from pipeline.io import write_json
    from pipeline.stages import _significant

    mode = cfg.loads.mode
    results = run_coupled(cfg, loads_mode=mode, progress=progress)
    fe = fe_solver(tuple(cfg.magnets), cfg.fem)
    doc = {"variant": f"self_consistent+{mode}", "solver": getattr(cfg.fem, "solver", "fe"),
           "diameters": {}}
    for case, r in zip(cfg.cases, results, strict=True):
        entry = {"status": r.status, "shapes_from_iteration": r.iterations}
        if r.loads:
            fe_loads = _solve_all(fe, case.diameter, r.centre_lines, cfg.sweep.depths)
            tips = {}
            for name, loads in (("solver", r.loads), ("fe", fe_loads)):
                act = loads_actuation(cfg, case, loads, mode)
                res = needle.simulate(case.diameter, case.insertion_force, cfg.tissue,
                                      cfg.model, actuation=act, bevel_sign=cfg.model.bevel_sign)
                tips[name] = _bevel(cfg, float(res.tip_deflection[-1]))
            moment = [_base_moment(x) for x in (r.loads[-1], fe_loads[-1])]
            entry.update(
                active_solver_mm=tips["solver"],
                active_fe_mm=tips["fe"],
                difference_mm=tips["solver"] - tips["fe"],
                base_moment_deepest_solver_mN_mm=moment[0] * 1e6,
                base_moment_deepest_fe_mN_mm=moment[1] * 1e6,
            )
            if progress is not None:
                progress(f"FE check d{case.diameter * 1e3:.2f}: {entry}")
        doc["diameters"][f"{case.diameter * 1e3:.2f}"] = entry
    write_json(out, _significant(doc))
    return doc
