"""TEAM Problem 13 (COMPUMAG): 3-D nonlinear magnetostatics of thin steel, on a half model.

A racetrack coil round a 3.2 mm steel plate; two 3.2 mm steel channels (C sections) face
the plate's top and bottom ends across 0.5 mm gaps, one rotated 180° about the axis from
the other. The flux runs up the plate, across the gaps into the channels' flanges, along
them, down the webs and back: most of the circuit's reluctance sits in the two gaps. The
answer asked for is the flux density averaged over 25 sections of the steel (Table 1),
|B| on a line in the air (Table 2) and at four points (Table 3), at 1000 and 3000 AT.

Geometry, coil and the section fluxes: :mod:`fem.benchmarks.team13_geometry`. Sources of
the dimensions, the B-H law and the measurements: ``docs/fem-verification.md`` (TEAM 13
section) and the headers of ``fem/data/*team13*``.

The model is the half z ≥ 0. The coil is symmetric about z = 0, so the field crosses that
plane normally: the scalar potential is constant on it (u = 0, the ``normal_plane`` of
:func:`fem.iron.magnetostatics.build_iron_problem`), and u = 0 on the far faces of an air
box. The coil is not meshed: its closed-form field (:mod:`fem.sources.coils`, current
sheets on straight sides and faceted arcs) is evaluated on the steel's surface only.

SI units.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from fem.benchmarks.team13_data import Team13Steel
from fem.benchmarks.team13_geometry import (
    STEEL_PARTS,
    TABLE3_POINTS_MM,
    Team13Geometry,
    plane_section_flux,
    section_flux,
    team13_winding,
)
from fem.iron.magnetostatics import IRON_INTORDER, build_iron_problem, solve_iron
from fem.meshing import MeshCounts, load_gmsh_model, pin_mesh_options
from fem.sources.coils import coil_source

__all__ = ["MM", "Team13Mesh", "Team13Result", "team13_mesh", "team13_solve"]

MM = 1e-3

@dataclasses.dataclass(frozen=True)
class Team13Mesh(MeshCounts):
    mesh: object
    sizes: dict
    seconds: float
    geometry: Team13Geometry = Team13Geometry()


def _boxes(g: Team13Geometry, sizes: dict) -> list:
    """Size boxes (h, lo (3,), hi (3,), transition thickness), m, for both channels."""
    out = []
    m = sizes["gap_margin"]
    fx0, fz0, t = g.flange_x[0], g.flange_z[0], g.thickness
    for s in (1.0, -1.0):  # the channel at x > 0 and its image
        xs = sorted((s * (t / 2 - m), s * (fx0 + m)))
        ys = sorted((s * (g.channel_y[0] - m), s * (g.plate_half_y + m)))
        lo, hi = (xs[0], ys[0], fz0 - m), (xs[1], ys[1], g.half_height + m)
        out.append((sizes["h_gap"], lo, hi, 4 * m))
        if sizes["h_steel_gap"] < sizes["h_steel"]:  # the flange's first `reach` from its tip
            xs = sorted((s * fx0, s * (fx0 + sizes["steel_gap_reach"])))
            ys = sorted(s * y for y in g.channel_y)
            out.append((sizes["h_steel_gap"], (xs[0], ys[0], fz0), (xs[1], ys[1], g.half_height),
                        10 * t))
        for part in STEEL_PARTS:
            b = g.part_box(part)
            lo, hi = b[:, 0].copy(), b[:, 1].copy()
            if s < 0:
                lo[:2], hi[:2] = -b[:2, 1], -b[:2, 0]
            out.append((sizes["h_steel"], lo, hi, 10 * t))
    b = g.part_box("plate")
    out.append((sizes["h_steel"], b[:, 0], b[:, 1], 10 * t))
    if sizes["h_steel_gap"] < sizes["h_steel"]:  # the plate's top `reach`
        lo = b[:, 0].copy()
        lo[2] = max(0.0, g.half_height - sizes["steel_gap_reach"])
        out.append((sizes["h_steel_gap"], lo, b[:, 1], 10 * t))
    return out


def team13_mesh(
    h_gap: float = 0.4 * MM,
    h_steel: float = 1.6 * MM,
    h_far: float = 40 * MM,
    gap_margin: float = 2.0 * MM,
    h_steel_gap: float | None = None,
    steel_gap_reach: float = 20 * MM,
    scale: float = 1.0,
    seed: int = 1,
    geometry: Team13Geometry | None = None,
) -> Team13Mesh:
    """Mesh the half model; every size times ``scale`` (mesh studies).

    h_gap : in a box round each gap, ``gap_margin`` beyond the plate's end and the flange's
    tip on every side; h_steel : in the steel (and a transition of 10 thicknesses round
    it); h_steel_gap : in the steel next to the gaps, the flanges' first ``steel_gap_reach``
    from their tips and the plate's top ``steel_gap_reach`` (None: h_steel); h_far : at the
    air box's far faces."""
    import gmsh

    g = Team13Geometry() if geometry is None else geometry
    hsg = h_steel if h_steel_gap is None else h_steel_gap
    sizes = dict(h_gap=h_gap * scale, h_steel=h_steel * scale, h_far=h_far * scale,
                 gap_margin=gap_margin, h_steel_gap=hsg * scale, steel_gap_reach=steel_gap_reach)
    for k, v in sizes.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"team13 mesh: {k} = {v!r} m must be > 0")
    if not sizes["h_gap"] <= sizes["h_steel_gap"] <= sizes["h_steel"] <= sizes["h_far"]:
        raise ValueError("team13 mesh: need h_gap <= h_steel_gap <= h_steel <= h_far")
    t0 = time.perf_counter()
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("team13")
        occ = gmsh.model.occ

        def box(b):
            return occ.addBox(b[0, 0], b[1, 0], b[2, 0], *np.diff(b, axis=1)[:, 0])

        plate = box(g.part_box("plate"))
        pieces = []  # (role, volume): each channel as flange, corner and web blocks
        for sgn in (1.0, -1.0):
            for part in STEEL_PARTS:
                b = g.part_box(part).copy()
                if sgn < 0:
                    b[:2] = -b[:2, ::-1]
                pieces.append((part, box(b)))
        air = occ.addBox(-g.box_half, -g.box_half, 0, 2 * g.box_half, 2 * g.box_half, g.box_top)
        _, mp = occ.fragment([(3, air)], [(3, plate)] + [(3, v) for _, v in pieces])
        occ.synchronize()
        roles = {"plate": [t for d, t in mp[1] if d == 3]}
        for (part, _), m in zip(pieces, mp[2:], strict=True):
            roles.setdefault(part, []).extend(t for d, t in m if d == 3)
        steel = [t for v in roles.values() for t in v]
        air_v = [t for d, t in mp[0] if d == 3 and t not in steel]
        if len(air_v) != 1 or [len(v) for v in roles.values()] != [1, 2, 2, 2]:
            raise RuntimeError("team13: gmsh fragment gave an unexpected topology")
        for role, vols in roles.items():
            gmsh.model.addPhysicalGroup(3, vols, name=role)
        gmsh.model.addPhysicalGroup(3, air_v, name="air")
        tol = 1e-6 * g.box_half
        far, mirror = [], []
        for _, s in gmsh.model.getEntities(2):
            bb = np.array(gmsh.model.getBoundingBox(2, s))
            if bb[5] < tol:
                mirror.append(s)
            elif (
                min(abs(bb[0] + g.box_half), abs(bb[3] - g.box_half)) < tol
                and abs(bb[0] - bb[3]) < tol
                or min(abs(bb[1] + g.box_half), abs(bb[4] - g.box_half)) < tol
                and abs(bb[1] - bb[4]) < tol
                or abs(bb[2] - g.box_top) < tol
                and abs(bb[5] - g.box_top) < tol
            ):
                far.append(s)
        if len(far) != 5 or len(mirror) < 4:
            raise RuntimeError(f"team13: found {len(far)} far faces, {len(mirror)} on z = 0")
        gmsh.model.addPhysicalGroup(2, far, name="outer")
        gmsh.model.addPhysicalGroup(2, mirror, name="mirror")
        f = gmsh.model.mesh.field
        ids = []
        for h, lo, hi, th in _boxes(g, sizes):
            b = f.add("Box")
            f.setNumber(b, "VIn", h)
            f.setNumber(b, "VOut", sizes["h_far"])
            for key, val in zip(("XMin", "YMin", "ZMin"), lo, strict=True):
                f.setNumber(b, key, float(val))
            for key, val in zip(("XMax", "YMax", "ZMax"), hi, strict=True):
                f.setNumber(b, key, float(val))
            f.setNumber(b, "Thickness", float(th))
            ids.append(b)
        grow = f.add("Box")  # a linear growth from the steel to the far faces
        f.setNumber(grow, "VIn", 4 * sizes["h_steel"])
        f.setNumber(grow, "VOut", sizes["h_far"])
        for key, val in zip(
            ("XMin", "XMax", "YMin", "YMax", "ZMin", "ZMax"),
            (-g.web_x[1], g.web_x[1], -g.channel_y[1], g.channel_y[1], 0, g.half_height),
            strict=True,
        ):
            f.setNumber(grow, key, float(val))
        f.setNumber(grow, "Thickness", float(g.box_half - g.web_x[1]))
        ids.append(grow)
        mn = f.add("Min")
        f.setNumbers(mn, "FieldsList", ids)
        f.setAsBackgroundMesh(mn)
        pin_mesh_options(gmsh, 0.5 * sizes["h_gap"], sizes["h_far"], seed, threads=1)
        # gmsh's Delaunay, not HXT: on the thin plates HXT spent ~20 CPU s improving
        # slivers for a 50k-tet mesh (and left q ~ 1e-13 without it); Delaunay takes
        # ~3 s and its worst quality is 0.008
        gmsh.option.setNumber("Mesh.Algorithm3D", 1)
        gmsh.model.mesh.generate(3)
        mesh = load_gmsh_model(gmsh, ("plate", *STEEL_PARTS, "air"), ("outer", "mirror"))
    finally:
        gmsh.finalize()
    return Team13Mesh(mesh=mesh, sizes=sizes, seconds=time.perf_counter() - t0, geometry=g)


@dataclasses.dataclass
class Team13Result:
    """One excitation: Table 1's section averages (T, by position), Table 2's |B| (T, by
    x in mm), Table 3's |B| (T), the mirror channel's sections (a symmetry check) and the
    plane sections' averages (:func:`plane_section_flux`, a check of the layer's)."""

    ampere_turns: float
    sections: dict
    mirror_sections: dict
    air_line: dict
    points: list
    newton_iterations: int
    residuals: list
    seconds: float
    cpu_seconds: float
    line_search_shortfalls: int = 0  # Newton line searches stopped at their step limit
    plane_sections: dict = dataclasses.field(default_factory=dict)
    #: CPU s of the set-up every excitation shares (the coil's field on the steel's
    #: surface, the assembly, the point finders); on the first excitation's result only.
    setup_cpu_seconds: float = 0.0


def team13_solve(
    tm: Team13Mesh,
    sections: list[dict],
    ampere_turns=(1000, 3000),
    steel=None,
    air_x_mm=tuple(range(10, 111, 10)),
    layers: int = 16,
    corner_segments: int = 12,
    rtol: float = 1e-8,
    order: int = 1,
    plane_sections: bool = False,
) -> list[Team13Result]:
    """Solve every excitation on ``tm`` (each warm-started from the previous one, scaled).

    sections : Table 1's rows (``position``, ``part``, ``coord_mm``), e.g. from
    :func:`fem.benchmarks.team13_data.read_measured`. order : the elements, 1 (P1) or 2
    (P2; :func:`fem.iron.magnetostatics.build_iron_problem`). plane_sections : also the
    plane sections' averages (:attr:`Team13Result.plane_sections`, a check of the layer
    flux the mesh study records; a few CPU seconds an excitation)."""
    steel = Team13Steel.from_csv() if steel is None else steel
    ats = [float(a) for a in ampere_turns]
    if not ats or any(not np.isfinite(a) or a <= 0 for a in ats):
        raise ValueError(f"team13.ampere_turns = {ampere_turns!r}: need values > 0 A")
    setup0 = time.process_time()
    g, mesh = tm.geometry, tm.mesh
    unit = team13_winding(1.0)
    src = coil_source([unit], layers=layers, corner_segments=corner_segments)
    prob = build_iron_problem(mesh, src, {k: steel for k in ("plate", *STEEL_PARTS)},
                              coils=[unit], normal_plane="mirror", order=order)
    finder = mesh.element_finder()
    if plane_sections:
        from scipy.spatial import cKDTree

        tree = cKDTree(mesh.p[:, mesh.t].mean(axis=1).T)
    air = np.array([[x * MM, 20 * MM, 55 * MM] for x in air_x_mm])
    pts3 = np.array(TABLE3_POINTS_MM) * MM
    out, u, prev = [], None, None
    setup = time.process_time() - setup0
    for at in ats:
        w0, c0 = time.perf_counter(), time.process_time()
        sol = solve_iron(prob, scale=at, u0=None if u is None else u * (at / prev), rtol=rtol)
        u, prev = sol.u, at

        def flux(r, image=False, sol=sol):
            return section_flux(mesh, g, sol.element_B, r["part"], r["coord_mm"] * MM, image,
                                G=prob.G, intorder=1 if order == 1 else IRON_INTORDER)

        sec = {r["position"]: flux(r) for r in sections}
        msec = {r["position"]: flux(r, image=True) for r in sections}

        def point_B(p, sol=sol):
            return np.linalg.norm(sol.element_B(finder(*p.T), p), axis=1).tolist()

        line = dict(zip(air_x_mm, point_B(air), strict=True))
        res = Team13Result(at, sec, msec, line, point_B(pts3), sol.iterations, sol.residuals,
                           time.perf_counter() - w0, time.process_time() - c0,
                           sol.line_search_shortfalls, setup_cpu_seconds=0.0 if out else setup)
        if plane_sections:  # the plane sections' check, outside the timing
            res.plane_sections = {r["position"]: plane_section_flux(
                mesh, g, sol.element_B, r["part"], r["coord_mm"] * MM, tree=tree)
                for r in sections}
        out.append(res)
    return out
