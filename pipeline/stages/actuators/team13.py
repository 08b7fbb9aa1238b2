"""``kind = "team13"``: TEAM Problem 13 (:mod:`fem.benchmarks.team13`) from its config, and
the files of its run.

Writes into the results folder:

* ``flux.csv``: ``position, part, z_mm, x_mm, ampere_turns, B_T, measured_G052_T,
  measured_G047_T, error_pct`` — one row per section of Table 1 (positions 1–25; ``z_mm``
  for the plate and the web, ``x_mm`` for the flange) and excitation. ``B_T`` is the
  component of B along the part averaged over the section (what a search coil reads);
  ``error_pct`` = (mean of the two specimens − FE)/mean, the project's rule, so a
  negative value is an FE flux above the measured one. Measurements exist at 1000 AT only;
* ``air_line.csv``: Table 2, |B| in the air at y = 20 mm, z = 55 mm (``position, x_mm,
  ampere_turns, B_T, measured_T, error_pct``; measured at 3000 AT only);
* ``points.csv``: Table 3, |B| at its four points (``point, x_mm, y_mm, z_mm,
  ampere_turns, B_T``);
* ``flux.png`` (+ PDF): Table 1 and Table 2, computed against measured;
* ``run.json`` (last): mesh size, Newton iterations, CPU/wall seconds, the error summary
  over the 23 sections other than 7 and 8, the image channel's agreement, warnings.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from fem.benchmarks.team13_geometry import TABLE3_POINTS_MM, Team13Geometry
from pipeline.config.conventions import error_pct
from pipeline.config.io import write_csv, write_json
from pipeline.stages.actuators.common import ActuatorConfig, curve_file, shortfall_warning

__all__ = ["OUTPUTS", "Team13Config", "error_summary", "solve", "write"]

MM = 1e-3
_G = Team13Geometry()
_POS_MM = {"unit": "mm", "gt": 0.0}
#: Sections left out of the headline error: where the flux turns at the gap.
TURNING = (7, 8)

#: The files :func:`write` writes, run.json last (make's targets; the first names the rule).
OUTPUTS = ("run.json", "flux.csv", "air_line.csv", "points.csv", "flux.png", "flux.pdf")


@dataclasses.dataclass(frozen=True)
class Geometry:
    """``[geometry]``: the steel and the air box (:class:`Team13Geometry`, whose defaults are
    the problem statement's)."""

    thickness: float = dataclasses.field(default=_G.thickness, metadata=_POS_MM)
    gap: float = dataclasses.field(default=_G.gap, metadata=_POS_MM)
    plate_half_y: float = dataclasses.field(default=_G.plate_half_y, metadata=_POS_MM)
    half_height: float = dataclasses.field(default=_G.half_height, metadata=_POS_MM)
    channel_y: tuple[float, float] = dataclasses.field(default=_G.channel_y, metadata=_POS_MM)
    channel_inner: float = dataclasses.field(default=_G.channel_inner, metadata=_POS_MM)
    box_half: float = dataclasses.field(default=_G.box_half, metadata=_POS_MM)
    box_top: float = dataclasses.field(default=_G.box_top, metadata=_POS_MM)

    def __post_init__(self):
        self.build()

    def build(self) -> Team13Geometry:
        return Team13Geometry(**dataclasses.asdict(self))


@dataclasses.dataclass(frozen=True)
class Coil:
    """``[coil]``: how the racetrack's closed-form field is built (its dimensions are the
    problem statement's, :func:`fem.benchmarks.team13.team13_winding`)."""

    #: Current sheets across the winding's wall.
    layers: int = dataclasses.field(default=16, metadata={"ge": 1, "le": 256})
    #: Straight pieces per rounded corner.
    corner_segments: int = dataclasses.field(default=12, metadata={"ge": 1, "le": 256})


@dataclasses.dataclass(frozen=True)
class Mesh:
    """``[mesh]``: element sizes (:func:`fem.benchmarks.team13.team13_mesh`), gmsh's seed."""

    h_gap: float = dataclasses.field(default=0.35 * MM, metadata=_POS_MM)
    h_steel: float = dataclasses.field(default=2.24 * MM, metadata=_POS_MM)
    h_far: float = dataclasses.field(default=28.0 * MM, metadata=_POS_MM)
    gap_margin: float = dataclasses.field(default=1.0 * MM, metadata=_POS_MM)
    #: The steel's size next to the gaps (the flanges' and the plate's ``steel_gap_reach``
    #: nearest them); unset: h_steel.
    h_steel_gap: float | None = dataclasses.field(default=None, metadata=_POS_MM)
    steel_gap_reach: float = dataclasses.field(default=20.0 * MM, metadata=_POS_MM)
    seed: int = dataclasses.field(default=1, metadata={"ge": 0})
    #: The elements: 1 (P1) or 2 (P2, :func:`fem.iron.magnetostatics.build_iron_problem`).
    order: int = dataclasses.field(default=2, metadata={"ge": 1, "le": 2})

    def __post_init__(self):
        if not self.h_gap <= self.h_steel <= self.h_far:
            raise ValueError("need h_gap <= h_steel <= h_far (the mesh grows outward)")
        if self.h_steel_gap is not None and not self.h_gap <= self.h_steel_gap <= self.h_steel:
            raise ValueError("need h_gap <= h_steel_gap <= h_steel (the mesh grows outward)")


@dataclasses.dataclass(frozen=True)
class Team13Config(ActuatorConfig):
    """A TEAM 13 run: excitations (A, i.e. ampere-turns), the steel's table, the Newton
    tolerance, the measurement files, and the sections above. SI units."""

    KIND = "team13"

    ampere_turns: tuple[float, ...] = dataclasses.field(
        default=(1000.0, 3000.0), metadata={"gt": 0.0, "le": 2.0e4, "min_len": 1})
    #: The steel's 27-point table (continued by Eq. 1 in :class:`Team13Steel`).
    bh_curve: str = "fem/data/bh_team13.csv"
    #: Table 1's measurements (both specimens) and Table 2's (3000 AT).
    measured: str = "fem/data/team13_measured.csv"
    air_line: str = "fem/data/team13_air_line.csv"
    newton_rtol: float = dataclasses.field(default=1e-8, metadata={"gt": 0.0, "lt": 1e-2})
    geometry: Geometry = dataclasses.field(default_factory=Geometry)
    coil: Coil = dataclasses.field(default_factory=Coil)
    mesh: Mesh = dataclasses.field(default_factory=Mesh)

    def named_files(self) -> dict[str, Path]:
        return {k: curve_file(getattr(self, k), k) for k in ("bh_curve", "measured", "air_line")}

    def steel(self):
        from fem.benchmarks.team13_data import Team13Steel

        return Team13Steel.from_csv(curve_file(self.bh_curve))


@dataclasses.dataclass
class Team13Run:
    mesh: Any
    sections: list
    air: list
    results: list
    mesh_cpu: float
    wall: float


def solve(cfg: Team13Config) -> Team13Run:
    """Mesh and solve every excitation."""
    from fem.benchmarks import team13 as bench
    from fem.benchmarks.team13_data import read_air_line, read_measured

    files = cfg.named_files()
    sections, air = read_measured(files["measured"]), read_air_line(files["air_line"])
    m = cfg.mesh
    c0, w0 = time.process_time(), time.perf_counter()
    tm = bench.team13_mesh(h_gap=m.h_gap, h_steel=m.h_steel, h_far=m.h_far,
                           gap_margin=m.gap_margin, h_steel_gap=m.h_steel_gap,
                           steel_gap_reach=m.steel_gap_reach, seed=m.seed,
                           geometry=cfg.geometry.build())
    mesh_cpu = time.process_time() - c0
    results = bench.team13_solve(tm, sections, cfg.ampere_turns, cfg.steel(),
                                 air_x_mm=tuple(r["x_mm"] for r in air), layers=cfg.coil.layers,
                                 corner_segments=cfg.coil.corner_segments, rtol=cfg.newton_rtol,
                                 order=m.order)
    return Team13Run(tm, sections, air, results, mesh_cpu, time.perf_counter() - w0)


def error_summary(rows: list[dict], ampere_turns: float) -> dict | None:
    """Mean |error|, mean signed error and worst |error| (%) over the sections other than
    :data:`TURNING` at ``ampere_turns``; None where nothing was measured."""
    e = [r["error_pct"] for r in rows if r["ampere_turns"] == ampere_turns
         and r["error_pct"] is not None and r["position"] not in TURNING]
    if not e:
        return None
    e = np.asarray(e)
    return dict(sections=len(e), mean_abs_pct=round(float(np.abs(e).mean()), 3),
                mean_pct=round(float(e.mean()), 3), worst_abs_pct=round(float(np.abs(e).max()), 3))


def write(cfg: Team13Config, run: Team13Run, outdir: Path) -> dict:
    """Write the files of :data:`OUTPUTS` into ``outdir``; returns run.json's record."""
    from pipeline.plot.actuators import team13_figure

    flux, air, pts = [], [], []
    for r in run.results:
        at = r.ampere_turns
        for s in run.sections:
            b = r.sections[s["position"]]
            g52 = s["measured_G052_T"] if at == 1000 else None
            g47 = s["measured_G047_T"] if at == 1000 else None
            mean = None if g52 is None else 0.5 * (g52 + g47)
            on_z = s["part"] != "flange"
            flux.append(dict(position=s["position"], part=s["part"],
                             z_mm=s["coord_mm"] if on_z else None,
                             x_mm=None if on_z else s["coord_mm"], ampere_turns=at,
                             B_T=round(b, 6), measured_G052_T=g52, measured_G047_T=g47,
                             error_pct=error_pct(mean, b)))
        for a in run.air:
            meas = a["measured_3000AT_T"] if at == 3000 else None
            b = r.air_line[a["x_mm"]]
            air.append(dict(position=a["position"], x_mm=a["x_mm"], ampere_turns=at,
                            B_T=round(b, 7), measured_T=meas, error_pct=error_pct(meas, b)))
        for k, (p, b) in enumerate(zip(TABLE3_POINTS_MM, r.points, strict=True), start=1):
            pts.append(dict(point=k, x_mm=p[0], y_mm=p[1], z_mm=p[2], ampere_turns=at,
                            B_T=round(b, 6)))
    outdir.mkdir(parents=True, exist_ok=True)
    for name, rows in (("flux.csv", flux), ("air_line.csv", air), ("points.csv", pts)):
        write_csv(outdir / name, list(rows[0]), [list(r.values()) for r in rows])
    team13_figure(outdir / "flux.png", flux, air)
    image = {r.ampere_turns: round(max(
        abs(r.mirror_sections[k] / r.sections[k] - 1) for k in r.sections
        if k not in TURNING) * 100, 3) for r in run.results}
    tm = run.mesh
    record = dict(
        kind=cfg.kind,
        summary="coils and soft iron in the 3-D FE; the flux through sections of thin "
                "saturating steel against search-coil and Hall-probe measurements",
        nodes=tm.nodes,
        tets=tm.tets,
        order=cfg.mesh.order,
        unknowns=tm.unknowns(cfg.mesh.order),
        sizes_m=tm.sizes,
        mesh_cpu_s=round(run.mesh_cpu, 2),
        setup_cpu_s=round(sum(r.setup_cpu_seconds for r in run.results), 2),
        newton_iterations={r.ampere_turns: r.newton_iterations for r in run.results},
        cpu_s={r.ampere_turns: round(r.cpu_seconds, 2) for r in run.results},
        wall_s={r.ampere_turns: round(r.seconds, 2) for r in run.results},
        total_wall_s=round(run.wall, 1),
        errors={r.ampere_turns: error_summary(flux, r.ampere_turns) for r in run.results},
        image_channel_max_diff_pct=image,
        line_search_shortfalls={r.ampere_turns: r.line_search_shortfalls for r in run.results},
        warnings=[w for r in run.results for w in [shortfall_warning(
            f"ampere_turns = {r.ampere_turns:g}", r.line_search_shortfalls)] if w],
        tables=[
            {"file": "flux.csv", "title": "Table 1: section averages against the measurements",
             "caption": "The component of B along the part averaged over each section; "
                        "error_pct = (mean of the two specimens − FE)/mean (1000 AT only)."},
            {"file": "air_line.csv", "title": "Table 2: |B| in the air, y = 20, z = 55 mm",
             "caption": "Measured with a Hall probe at 3000 AT only."},
            {"file": "points.csv", "title": "Table 3: |B| at the four points",
             "caption": "No measurement: a comparison between methods."},
        ],
        figures=[{"file": "flux.png", "title": "Computed against measured",
                  "caption": "Table 1 by position (both specimens at 1000 AT) and Table 2."}],
    )
    write_json(outdir / "run.json", json.loads(json.dumps(record, default=str)))
    return record
