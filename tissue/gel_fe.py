"""The gel's foundation stiffnesses from a 3-D linear-elastic FE model (scikit-fem, gmsh OCC).

SI units for all inputs and outputs.

A block of gel holds a straight cylindrical tunnel of the needle's diameter ``d`` along +x
from the entry face (x = 0) to the embedded length ``L``.  The tunnel wall is given a
rigid-section displacement, bonded (no slip):

* **lateral**: ``u = v(x) e_y`` with a deflection mode ``v`` (``LATERAL_MODES``);
* **axial**: ``u = w e_x`` with ``w`` uniform (the needle is axially rigid compared with
  the gel: EA/L ≈ 140 kN/m against k_a·L ≈ 1.5 kN/m for the paper's needles).

The wall reaction r(x) (force per length) then gives the energy-consistent Winkler moduli

    K_T = ∫ r·v dx / ∫ v² dx,      k_a = ∫ r_x·w dx / ∫ w² dx,

both in N/m² (force per length per displacement).  ``∫ r·v dx`` is read as the work of
the wall reactions on the prescribed displacements, ``xᵀKx`` of the discrete system,
which equals twice the strain energy.

**Formulation.**  Mixed displacement–pressure (Taylor–Hood P2/P1), σ = 2G ε(u) − p I,
p = −λ div u:

    [ A    −Bᵀ  ] [u]   [0]      A = ∫ 2G ε(u):ε(v),   B = ∫ q div u,
    [ −B  −M/λ  ] [p] = [0],     M = ∫ p q   (P1 pressure mass matrix)

so ν → 1/2 (1/λ → 0) stays finite: no volumetric locking.  The held unknowns are
eliminated and the rest solved by preconditioned MINRES (:func:`_solve_dirichlet`; a
direct SuperLU solve of the same system gave the same K_T to 1e-7 but took 6× the CPU
time at 59k unknowns).  The problem is linear in E for fixed ν and geometry, so it is solved
once per unit E and scaled.

**Geometry and mesh.**  The lateral and the axial modes are both symmetric about the
plane z = 0 through the tunnel's axis, so only z ≥ 0 is meshed (u_z = 0 on z = 0).
The cross-section (y, z) is meshed with triangles graded from ``wall_cells``·d at the
tunnel to ``size_far`` at the walls and extruded along x in layers that are thin
(``layer_end``·d) at the entry face and at the tunnel's end and thick (``layer_max``) in
between: the field varies on the scale of d across the tunnel but on the scale of the
mode (centimetres) along it, except within a few diameters of its two ends.  A mesh
with isotropic d/4 elements along a 150 mm tunnel would need millions of unknowns.

**Faces** (:class:`Block`; the default :data:`GEL_BLOCK`, one container face 60 mm off
and the rest far, docs/tissue.md says why): the far end (x = X), the bottom (y = −H_b)
and the side walls (z = ±W) are fixed; the top (y = +H_t) and the entry face (x = 0) are
free; the tunnel's end face (its bottom, at x = L) is free, as
behind a bevel tip the gel is cut, not pushed.  y is vertical here, so the deflection
plane x–y is vertical; the side walls then stay alike for the z-symmetry.

Results are cached on disk (``cache_dir``): a JSON file per input set, named by a hash
of every input that changes the answer, so studies never rerun the FE per sample.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "Block",
    "GEL_BLOCK",
    "GEL_MESH",
    "GelFoundation",
    "LATERAL_MODES",
    "MeshSettings",
    "PHANTOM_BLOCK",
    "gel_foundation",
    "gel_foundation_modes",
    "is_cached",
    "mode_shape",
    "sphere_force_fe",
    "tunnel_mesh",
]

#: Bump when a change of this module changes its numbers (part of the cache key).
SCHEMA = 1

#: Lateral deflection modes v(x)/v_ref on [0, L]: a rigid translation; a rotation about
#: the entry point (v ∝ x, as a tip-loaded stiff needle); a constant-curvature bend
#: (v ∝ x², a needle steered on an arc from a straight entry); and "tip", the deflection
#: of a long beam on a Winkler foundation under a load at its free end (Hetényi),
#: v = e^{−s/λ} cos(s/λ) with s = L − x and the decay length λ = (4EI/K_T)^{1/4}: the
#: needle's deflection relative to its tunnel, which dies out within ~λ of the tip.
LATERAL_MODES = ("uniform", "linear", "parabolic", "tip")


def mode_shape(mode: str, L: float = 1.0,
               decay_length: float | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """v(x) on x ∈ [0, L] (m) for a name in :data:`LATERAL_MODES`; "tip" needs
    ``decay_length`` λ (m)."""
    if mode == "tip":
        if decay_length is None or not (math.isfinite(decay_length) and decay_length > 0):
            raise ValueError(f"decay_length = {decay_length!r}: mode 'tip' needs a decay "
                             "length > 0 m")
        lam = float(decay_length)

        def tip(x):
            s = (L - np.asarray(x, float)) / lam
            return np.exp(-s) * np.cos(s)

        return tip
    shapes = {
        "uniform": lambda x: np.ones_like(np.asarray(x, float)),
        "linear": lambda x: np.asarray(x, float) / L,
        "parabolic": lambda x: (np.asarray(x, float) / L) ** 2,
    }
    if mode not in shapes:
        raise ValueError(f"mode = {mode!r}: must be one of {LATERAL_MODES}")
    return shapes[mode]


@dataclass(frozen=True)
class Block:
    """The gel block around the tunnel, m.  The tunnel runs along +x from the entry
    face x = 0 at (y, z) = (0, 0); the block spans x ∈ [0, L + beyond],
    y ∈ [−below, above], z ∈ [−half_width, half_width]."""

    beyond: float  #: gel beyond the tunnel's end, m
    below: float  #: tunnel axis to the (fixed) bottom, m
    above: float  #: tunnel axis to the (free) top, m
    half_width: float  #: tunnel axis to each (fixed) side wall, m

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"block.{name} = {value!r}: must be a finite length > 0 m")

    def scaled(self, factor: float) -> Block:
        """The same block with every distance from the tunnel multiplied by ``factor``."""
        return Block(*(factor * v for v in asdict(self).values()))


#: The phantom block.  The paper gives no phantom dimensions: it inserts 150 mm, puts
#: the passive needles 50–70 mm from the gel's side boundary (and checked that 14 mm
#: changed the tip deflection by 4.5 %).  So: 50 mm of gel beyond a 150 mm tunnel and
#: 60 mm (the middle of 50–70 mm) from the axis to every side, bottom and top.
PHANTOM_BLOCK = Block(beyond=50e-3, below=60e-3, above=60e-3, half_width=60e-3)


#: The block the FE models by default (docs/tissue.md, "The block: container faces and
#: truncation", where the reasons are written down): one container face, fixed, 60 mm from
#: the tunnel's axis (the paper's passive needles ran 50-70 mm from the gel's boundary),
#: and every other face far enough (240 mm) to stand for gel that goes on: the paper gives
#: no other dimension, so the domain is a truncation there, and doubling those distances
#: must move K_T and k_a by < 2 % (scripts/gel_block_study.py).
GEL_BLOCK = Block(beyond=240e-3, below=60e-3, above=240e-3, half_width=240e-3)


@dataclass(frozen=True)
class MeshSettings:
    """Mesh grading, relative to the needle diameter d where it says so.

    wall_cells : cross-section element size at the tunnel wall, in units of d.
    growth : increase of the cross-section size per unit distance from the tunnel.
    size_far : largest cross-section size, m.
    layer_end : first layer thickness at the entry face and at the tunnel's end, in d.
    layer_ratio : thickness ratio of successive layers near the ends.
    layer_max : thickest layer along x, m.
    seed : gmsh's random seed (repeatable meshes).

    The defaults were set from one-at-a-time changes on the 0.38 mm needle (L = 150 mm,
    ν = 0.49, from wall_cells 0.5, growth 0.6, layer_max 30 mm, layer_ratio 2): K_T moved
    +0.28 % for wall_cells 0.5 → 0.35, −0.19 % for growth 0.6 → 0.4, −0.03 % for
    layer_max 30 → 15 mm and −0.02 % for layer_ratio 2 → 1.5 (k_a: +0.36, −0.10, −0.04,
    −0.03 %).  The refined-mesh check is in scripts/tissue_foundation_study.py.
    """

    wall_cells: float = 0.35
    growth: float = 0.6
    size_far: float = 20e-3
    layer_end: float = 1.0
    layer_ratio: float = 2.0
    layer_max: float = 30e-3
    seed: int = 1

    def __post_init__(self):
        for name in ("wall_cells", "growth", "size_far", "layer_end", "layer_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"mesh.{name} = {value!r}: must be > 0")
        if not self.layer_ratio >= 1.0:
            raise ValueError(f"mesh.layer_ratio = {self.layer_ratio!r}: must be >= 1")

    def refined(self, factor: float = 2.0) -> MeshSettings:
        """Every size divided by ``factor`` (the growth and the layer ratio too)."""
        return MeshSettings(
            wall_cells=self.wall_cells / factor,
            growth=self.growth / factor,
            size_far=self.size_far / factor,
            layer_end=self.layer_end / factor,
            layer_ratio=self.layer_ratio ** (1.0 / factor),
            layer_max=self.layer_max / factor,
            seed=self.seed,
        )


#: The mesh of :data:`GEL_BLOCK`: the defaults with the cross-section's size allowed to
#: grow to 60 mm far from the tunnel, where the field is smooth (the far mesh halved moves
#: K_T and k_a by the amounts in docs/tissue.md).
GEL_MESH = MeshSettings(size_far=60e-3)


@dataclass(frozen=True)
class GelFoundation:
    """Foundation stiffnesses of the gel around a tunnel, SI.

    K_T : N/m² — lateral Winkler modulus for the mode (force per length per deflection).
    k_a : N/m² — axial shaft stiffness (force per length per axial displacement).
    """

    K_T: float
    k_a: float
    E: float  #: Pa
    nu: float
    diameter: float  #: m
    length: float  #: m, embedded length L
    mode: str
    n_elements: int  #: tetrahedra in the half model
    n_unknowns: int  #: u (P2) + p (P1) unknowns before condensation
    solve_cpu_s: float  #: CPU time of assembly + solve (process time), s
    solve_wall_s: float  #: wall time of the same, s
    cached: bool = False  #: True if read from the cache (times are those of the run)
    settings: dict = field(default_factory=dict, compare=False)


def _check_inputs(E, nu, d, L):
    if not (math.isfinite(E) and E > 0):
        raise ValueError(f"E = {E!r}: must be a finite modulus > 0 Pa")
    if not (math.isfinite(nu) and 0.0 < nu <= 0.5):
        raise ValueError(f"nu = {nu!r}: the mixed FE takes 0 < nu <= 0.5")
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"d = {d!r}: must be a diameter > 0 m")
    if not (math.isfinite(L) and L > d):
        raise ValueError(f"L = {L!r}: must be an embedded length > d = {d:g} m")


def _layers(length: float, first_start: float, first_end: float, thickest: float,
            ratio: float) -> np.ndarray:
    """Layer thicknesses over ``length``: geometric from ``first_start`` (at 0) and
    ``first_end`` (at ``length``; 0 = no grading there) up to ``thickest``."""

    def ramp(h):
        out = []
        while 0 < h < thickest and sum(out) + h < 0.45 * length:
            out.append(h)
            h *= ratio
            if ratio == 1.0:
                break
        return out

    a, b = ramp(first_start), ramp(first_end)
    rest = length - sum(a) - sum(b)
    n = max(1, math.ceil(rest / thickest - 1e-9))
    return np.array(a + [rest / n] * n + b[::-1])


def tunnel_mesh(d: float, L: float, block: Block = GEL_BLOCK,
                mesh: MeshSettings = GEL_MESH):
    """Half (z ≥ 0) tetrahedral mesh of the block with the tunnel, as a ``skfem.MeshTet``.

    Named boundaries: ``tunnel`` (the wall, x ≤ L), ``symmetry`` (z = 0), ``fixed``
    (x = X, y = −below, z = half_width), and ``free`` (the rest).
    """
    import gmsh
    from skfem import MeshTet

    r0 = d / 2.0
    X = L + block.beyond
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.RandomSeed", mesh.seed)
        gmsh.model.add("tunnel")
        occ = gmsh.model.occ

        def pt(y, z):
            return occ.addPoint(0.0, y, z)

        pc, pl, ptop, pr = pt(0, 0), pt(-r0, 0), pt(0, r0), pt(r0, 0)
        pa, pb = pt(-block.below, 0), pt(block.above, 0)
        pcc, pd = pt(block.above, block.half_width), pt(-block.below, block.half_width)
        a1, a2 = occ.addCircleArc(pr, pc, ptop), occ.addCircleArc(ptop, pc, pl)
        lines = [occ.addLine(pa, pl), occ.addLine(pr, pb), occ.addLine(pb, pcc),
                 occ.addLine(pcc, pd), occ.addLine(pd, pa)]
        gel = occ.addPlaneSurface([occ.addCurveLoop([lines[0], -a2, -a1] + lines[1:])])
        disc = occ.addPlaneSurface([occ.addCurveLoop([occ.addLine(pl, pr), a1, a2])])
        t1 = _layers(L, mesh.layer_end * d, mesh.layer_end * d, mesh.layer_max,
                     mesh.layer_ratio)
        t2 = _layers(block.beyond, mesh.layer_end * d, 0.0, 2 * mesh.layer_max,
                     mesh.layer_ratio)
        out1 = occ.extrude([(2, gel), (2, disc)], L, 0, 0, numElements=[1] * t1.size,
                           heights=list(np.cumsum(t1) / L))
        vols1 = [t for t in out1 if t[0] == 3]
        tops = [out1[i - 1] for i, t in enumerate(out1) if t[0] == 3]
        out2 = occ.extrude(tops, block.beyond, 0, 0, numElements=[1] * t2.size,
                           heights=list(np.cumsum(t2) / block.beyond))
        vols2 = [t for t in out2 if t[0] == 3]
        occ.synchronize()
        occ.remove([vols1[1]])  # the needle's own volume: the tunnel is a hole
        occ.synchronize()
        fields = gmsh.model.mesh.field
        dist = fields.add("Distance")
        fields.setNumbers(dist, "CurvesList", [a1, a2])
        fields.setNumber(dist, "Sampling", 100)
        size = fields.add("MathEval")
        fields.setString(size, "F", f"min({mesh.wall_cells * d}+{mesh.growth}*F{dist},"
                                    f"{mesh.size_far})")
        fields.setAsBackgroundMesh(size)
        for key in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints",
                    "Mesh.MeshSizeFromCurvature"):
            gmsh.option.setNumber(key, 0)
        group = gmsh.model.addPhysicalGroup(3, [vols1[0][1]] + [v[1] for v in vols2],
                                            name="gel")
        gmsh.model.mesh.generate(3)
        tets = []
        for vt in gmsh.model.getEntitiesForPhysicalGroup(3, group):
            types, _, conn = gmsh.model.mesh.getElements(3, vt)
            for typ, c in zip(types, conn, strict=True):
                if typ != 4:  # 4-node tetrahedra only
                    raise RuntimeError(f"gmsh returned element type {typ}, not a tetrahedron")
                tets.append(np.asarray(c, dtype=np.int64).reshape(-1, 4))
        tags, coords, _ = gmsh.model.mesh.getNodes()
    finally:
        gmsh.finalize()
    t = np.vstack(tets)
    xyz = np.asarray(coords).reshape(-1, 3)
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags.astype(np.int64)] = np.arange(tags.size)
    used, inverse = np.unique(lookup[t], return_inverse=True)  # drop orphan nodes
    m = MeshTet(xyz[used].T.copy(), inverse.reshape(t.shape).T.copy())
    tol = 1e-6 * d

    def radial(x):
        return np.hypot(x[1], x[2])

    # boundary facets only, tested at their centroids (which lie inside curved faces)
    return m.with_boundaries({
        "tunnel": lambda x: (radial(x) < 1.2 * r0) & (x[0] > tol) & (x[0] < L - tol)
        & (x[2] > tol),
        "symmetry": lambda x: np.abs(x[2]) < tol,
        "fixed": lambda x: (np.abs(x[0] - X) < tol) | (np.abs(x[1] + block.below) < tol)
        | (np.abs(x[2] - block.half_width) < tol),
    })


def _mixed_system(mesh, nu: float):
    """Block matrix of the u–p problem per unit E, its bases and the u-unknown count."""
    from scipy.sparse import bmat
    from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementVector, asm
    from skfem.helpers import ddot, div, sym_grad

    mu = 0.5 / (1.0 + nu)  # G per unit E
    inv_lam = (1.0 + nu) * (1.0 - 2.0 * nu) / nu  # 1/λ per unit E (0 at ν = 1/2)
    ub = Basis(mesh, ElementVector(ElementTetP2()), intorder=2)
    pb = ub.with_element(ElementTetP1())

    @BilinearForm
    def deviatoric(u, v, w):
        return 2.0 * mu * ddot(sym_grad(u), sym_grad(v))

    @BilinearForm
    def divergence(u, q, w):
        return q * div(u)

    A = asm(deviatoric, ub)
    B = asm(divergence, ub, pb)
    M = _pressure_mass(pb)
    K = bmat([[A, -B.T], [-B, -inv_lam * M]], format="csr")
    return K, ub, pb


def _rigid_modes(ub, rows: np.ndarray) -> np.ndarray:
    """The six rigid-body modes of the P2 vector basis at the unknowns ``rows``,
    shape (len(rows), 6): the near-null space that smoothed aggregation needs."""
    comp = np.zeros(ub.N, dtype=int)
    for k in range(3):
        comp[ub.nodal_dofs[k]] = k
        comp[ub.edge_dofs[k]] = k
    X = ub.doflocs
    modes = np.zeros((ub.N, 6))
    for k in range(3):
        modes[comp == k, k] = 1.0
    for col, (i, j) in zip((3, 4, 5), ((1, 2), (2, 0), (0, 1)), strict=True):
        # rotation about the axis normal to (i, j): u_i = −x_j, u_j = x_i
        modes[comp == i, col] = -X[j, comp == i]
        modes[comp == j, col] = X[i, comp == j]
    return modes[rows]


#: MINRES tolerance (relative residual) of the u–p solve.
RTOL = 1e-10
MAXITER = 5000


def _solve_dirichlet(K, ub, pb, nu: float, dofs: np.ndarray,
                     values: list[np.ndarray]) -> tuple[list[float], int]:
    """For each prescribed vector ``values[i]`` (u-unknowns, nonzero only on ``dofs``),
    solve with all ``dofs`` held and return xᵀKx (the reactions' work) and the largest
    MINRES iteration count.

    MINRES with the block-diagonal preconditioner diag(AMG(A), S), where AMG is pyamg's
    smoothed aggregation with the rigid-body modes and S = (1/(2G) + 1/λ)·diag(M), the
    lumped pressure mass matrix scaled as the Schur complement; the iteration count does
    not grow as ν → 1/2.  A solver that does not converge is an error, never a number.
    """
    import pyamg
    from scipy.sparse.linalg import LinearOperator, minres

    n, n_u = K.shape[0], ub.N
    free = np.setdiff1d(np.arange(n), dofs)
    Kf = K[free]
    Kff = Kf[:, free].tocsr()
    Kfd = Kf[:, dofs].tocsr()
    free_u = free[free < n_u]
    nfu = free_u.size
    amg = pyamg.smoothed_aggregation_solver(
        Kff[:nfu, :nfu], B=_rigid_modes(ub, free_u), symmetry="symmetric",
        strength=("symmetric", {"theta": 0.0}), max_coarse=2000,
    ).aspreconditioner(cycle="V")
    mu = 0.5 / (1.0 + nu)
    inv_lam = (1.0 + nu) * (1.0 - 2.0 * nu) / nu
    lumped = np.asarray(_pressure_mass(pb).sum(axis=1)).ravel()
    schur = (1.0 / (2.0 * mu) + inv_lam) * lumped

    def apply(r):
        out = np.empty_like(r)
        out[:nfu] = amg @ r[:nfu]
        out[nfu:] = r[nfu:] / schur
        return out

    prec = LinearOperator(Kff.shape, matvec=apply, dtype=float)
    works, iters = [], 0
    for val in values:
        x = np.zeros(n)
        x[: val.size] = val
        count = [0]

        def step(_xk, count=count):
            count[0] += 1

        rhs = -(Kfd @ x[dofs])
        sol, info = minres(Kff, rhs, M=prec, rtol=RTOL, maxiter=MAXITER, callback=step)
        if info != 0 or not np.all(np.isfinite(sol)):
            raise RuntimeError(f"gel FE: MINRES did not converge (info = {info}, "
                               f"{count[0]} iterations)")
        x[free] = sol
        works.append(float(x @ (K @ x)))
        iters = max(iters, count[0])
    return works, iters


def _pressure_mass(pb):
    from skfem import BilinearForm, asm

    @BilinearForm
    def mass(p, q, w):
        return p * q

    return asm(mass, pb)


def _cache_path(cache_dir, key: dict) -> Path:
    text = json.dumps(key, sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return Path(cache_dir) / f"gel_fe_{digest}.json"


def _cache_key(nu, d, L, mode, decay_length, block, mesh) -> dict:
    key = {"schema": SCHEMA, "nu": float(nu), "d": float(d), "L": float(L), "mode": mode,
           "block": asdict(block), "mesh": asdict(mesh)}
    if mode == "tip":
        key["decay_length"] = float(decay_length)
    return key


def _write_cache(path: Path, rec: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(rec, fh, indent=1)
    os.replace(tmp, path)


def _solve_modes(nu: float, d: float, L: float, shapes: list, block: Block,
                 mesh: MeshSettings) -> tuple[list[float], float, dict]:
    """Per unit E: K_T/E for each lateral shape v(x) and k_a/E, from one mesh, one
    assembly and one AMG hierarchy (a MINRES solve per mode); and the run's record."""
    m = tunnel_mesh(d, L, block, mesh)
    c0, w0 = time.process_time(), time.perf_counter()
    K, ub, pb = _mixed_system(m, nu)
    held = ub.get_dofs(["tunnel", "fixed"]).all()
    sym = ub.get_dofs("symmetry").all("u^3")
    dofs = np.union1d(held, sym)
    wall = ub.get_dofs("tunnel")
    xs = ub.doflocs[0]
    iy = wall.all("u^2")
    values = []
    for shape in shapes:
        lateral = np.zeros(ub.N)
        lateral[iy] = shape(np.clip(xs[iy], 0.0, L))
        values.append(lateral)
    axial = np.zeros(ub.N)
    axial[wall.all("u^1")] = 1.0
    works, iters = _solve_dirichlet(K, ub, pb, nu, dofs, [*values, axial])
    cpu, wall_t = time.process_time() - c0, time.perf_counter() - w0
    gauss, wts = np.polynomial.legendre.leggauss(32)
    edges = np.linspace(0.0, L, 65)  # composite Gauss: the "tip" mode varies on λ ≪ L
    xq = (0.5 * (edges[:-1, None] + edges[1:, None])
          + 0.5 * (edges[1:, None] - edges[:-1, None]) * gauss).ravel()
    wq = (0.5 * (edges[1:, None] - edges[:-1, None]) * wts).ravel()
    # half model: the full model's work is twice; energy ½K∫v² = full work / 2
    K_T = [2.0 * w / float(np.sum(wq * shape(xq) ** 2)) for w, shape in zip(works, shapes,
                                                                             strict=False)]
    run = {"n_elements": int(m.nelements), "n_unknowns": int(K.shape[0]), "iterations": iters,
           "solve_cpu_s": cpu, "solve_wall_s": wall_t}
    return K_T, 2.0 * works[-1] / L, run


def gel_foundation_modes(
    E: float,
    nu: float,
    d: float,
    L: float,
    *,
    modes: list[tuple[str, float | None]],
    block: Block = GEL_BLOCK,
    mesh: MeshSettings = GEL_MESH,
    cache_dir: str | os.PathLike | None = None,
) -> list[GelFoundation]:
    """:func:`gel_foundation` for several lateral ``modes`` ((mode, decay_length) pairs) of
    one gel and tunnel: the modes not in the cache share one mesh, assembly and AMG
    hierarchy (one MINRES solve each, and one axial solve), and each is cached under the
    key :func:`gel_foundation` would use.  The times recorded are those of the shared run."""
    _check_inputs(E, nu, d, L)
    shapes = [mode_shape(mode, L, lam) for mode, lam in modes]
    keys = [_cache_key(nu, d, L, mode, lam, block, mesh) for mode, lam in modes]
    paths = [_cache_path(cache_dir, k) if cache_dir is not None else None for k in keys]
    recs: list[dict | None] = [json.loads(p.read_text()) if p is not None and p.exists()
                               else None for p in paths]
    todo = [i for i, r in enumerate(recs) if r is None]
    if todo:
        K_T, k_a, run = _solve_modes(nu, d, L, [shapes[i] for i in todo], block, mesh)
        for i, kt in zip(todo, K_T, strict=True):
            recs[i] = {"K_T_per_E": kt, "k_a_per_E": k_a, **run, "key": keys[i]}
            if paths[i] is not None:
                _write_cache(paths[i], recs[i])
    return [GelFoundation(E * r["K_T_per_E"], E * r["k_a_per_E"], E, nu, d, L, mode,
                          r["n_elements"], r["n_unknowns"], r["solve_cpu_s"], r["solve_wall_s"],
                          cached=i not in todo, settings=keys[i])
            for i, (r, (mode, _)) in enumerate(zip(recs, modes, strict=True))]


def is_cached(nu: float, d: float, L: float, *, mode: str = "uniform",
              decay_length: float | None = None, block: Block = GEL_BLOCK,
              mesh: MeshSettings = GEL_MESH, cache_dir=None) -> bool:
    """True if :func:`gel_foundation` with these inputs would read its cache, not solve."""
    key = _cache_key(nu, d, L, mode, decay_length, block, mesh)
    return cache_dir is not None and _cache_path(cache_dir, key).exists()


def gel_foundation(
    E: float,
    nu: float,
    d: float,
    L: float,
    *,
    mode: str = "uniform",
    decay_length: float | None = None,
    block: Block = GEL_BLOCK,
    mesh: MeshSettings = GEL_MESH,
    cache_dir: str | os.PathLike | None = None,
) -> GelFoundation:
    """K_T and k_a (N/m²) of the gel (E Pa, ν) around a tunnel of diameter d (m) and
    embedded length L (m), for the lateral ``mode`` (:data:`LATERAL_MODES`; "tip" with
    its ``decay_length`` in m) and a uniform axial translation.  One FE solve per unit
    E, scaled by E; with ``cache_dir`` the per-unit-E result is read from or written to
    a JSON file keyed by every input."""
    return gel_foundation_modes(E, nu, d, L, modes=[(mode, decay_length)], block=block,
                                mesh=mesh, cache_dir=cache_dir)[0]


def sphere_force_fe(nu: float, a: float = 1.0, b: float = 20.0, *, size_inner: float = 0.15,
                    growth: float = 0.3, G: float = 1.0):
    """Force (N) on a rigid sphere of radius ``a`` translated by a unit displacement (m)
    inside a concentric fixed spherical shell of radius ``b``, by the same u–p solver
    (half model z ≥ 0).  Returns ``(F, n_unknowns)``.  Verification only."""
    import gmsh
    from skfem import MeshTet

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        occ = gmsh.model.occ
        outer, inner = occ.addSphere(0, 0, 0, b), occ.addSphere(0, 0, 0, a)
        shell, _ = occ.cut([(3, outer)], [(3, inner)])
        cutter = occ.addBox(-2 * b, -2 * b, -2 * b, 4 * b, 4 * b, 2 * b)
        half, _ = occ.cut(shell, [(3, cutter)])
        occ.synchronize()
        inner_faces = [s[1] for s in gmsh.model.getBoundary(half, oriented=False)
                       if abs(gmsh.model.occ.getMass(2, s[1]) - 2 * np.pi * a * a) < 1e-3 * a * a]
        fields = gmsh.model.mesh.field
        dist = fields.add("Distance")
        fields.setNumbers(dist, "SurfacesList", inner_faces)
        size = fields.add("MathEval")
        fields.setString(size, "F", f"{size_inner * a}+{growth}*F{dist}")
        fields.setAsBackgroundMesh(size)
        for key in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints",
                    "Mesh.MeshSizeFromCurvature"):
            gmsh.option.setNumber(key, 0)
        gmsh.model.addPhysicalGroup(3, [v[1] for v in half], name="gel")
        gmsh.model.mesh.generate(3)
        types, _, conn = gmsh.model.mesh.getElements(3)
        t = np.asarray(conn[list(types).index(4)], dtype=np.int64).reshape(-1, 4)
        tags, coords, _ = gmsh.model.mesh.getNodes()
    finally:
        gmsh.finalize()
    xyz = np.asarray(coords).reshape(-1, 3)
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags.astype(np.int64)] = np.arange(tags.size)
    used, inverse = np.unique(lookup[t], return_inverse=True)
    m = MeshTet(xyz[used].T.copy(), inverse.reshape(t.shape).T.copy())
    radius = np.linalg.norm
    m = m.with_boundaries({
        # boundary facets, tested at their centroids (inside the curved faces)
        "inner": lambda x: (radius(x, axis=0) < 2.0 * a) & (x[2] > 1e-9 * b),
        "outer": lambda x: (radius(x, axis=0) > 0.5 * b) & (x[2] > 1e-9 * b),
        "symmetry": lambda x: np.abs(x[2]) < 1e-9 * b,
    })
    E = 2.0 * G * (1.0 + nu)
    K, ub, pb = _mixed_system(m, nu)  # per unit E: the work scales with E
    dofs = np.union1d(ub.get_dofs(["inner", "outer"]).all(), ub.get_dofs("symmetry").all("u^3"))
    val = np.zeros(ub.N)
    val[ub.get_dofs("inner").all("u^1")] = 1.0
    (work,), _ = _solve_dirichlet(K, ub, pb, nu, dofs, [val])
    return 2.0 * E * work, int(K.shape[0])
