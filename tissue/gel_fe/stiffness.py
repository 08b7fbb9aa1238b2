"""K_T and k_a of the gel around a tunnel from the FE: one mesh, one assembly and one LU
for every lateral mode and the axial one, scaled by E, cached on disk. SI units."""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from tissue.gel_fe.cache import cache_key, cache_path, read_cache, write_cache
from tissue.gel_fe.geometry import GEL_BLOCK, GEL_MESH, Block, MeshSettings, mode_shape
from tissue.gel_fe.mesh import tunnel_mesh
from tissue.gel_fe.solver import METHODS, choose_method, mixed_system, solve_dirichlet

__all__ = ["FE_NU_RANGE", "GelFoundation", "fe_takes_nu", "gel_foundation", "gel_foundation_modes",
           "is_cached"]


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


#: The Poisson's ratios the mixed FE takes, 0 < ν <= 1/2 (1/λ = (1+ν)(1−2ν)/(νE) is
#: infinite at ν = 0; an auxetic gel, ν < 0, is not modelled).
FE_NU_RANGE = "0 < nu <= 0.5"


def fe_takes_nu(nu: float) -> bool:
    """True if the mixed FE takes Poisson's ratio ``nu`` (:data:`FE_NU_RANGE`)."""
    return math.isfinite(nu) and 0.0 < nu <= 0.5


def _check_inputs(E, nu, d, L):
    if not (math.isfinite(E) and E > 0):
        raise ValueError(f"E = {E!r}: must be a finite modulus > 0 Pa")
    if not fe_takes_nu(nu):
        raise ValueError(f"nu = {nu!r}: the mixed FE takes {FE_NU_RANGE}")
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"d = {d!r}: must be a diameter > 0 m")
    if not (math.isfinite(L) and L > d):
        raise ValueError(f"L = {L!r}: must be an embedded length > d = {d:g} m")


def _solve_modes(nu: float, d: float, L: float, shapes: list, block: Block,
                 mesh: MeshSettings, solver: str = "auto") -> tuple[list[float], float, dict]:
    """Per unit E: K_T/E for each lateral shape v(x) and k_a/E, from one mesh, one
    assembly and one factorisation (a solve per mode); and the run's record."""
    m = tunnel_mesh(d, L, block, mesh)
    c0, w0 = time.process_time(), time.perf_counter()
    K, ub, pb = mixed_system(m, nu)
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
    works, iters = solve_dirichlet(K, ub, pb, nu, dofs, [*values, axial], method=solver)
    cpu, wall_t = time.process_time() - c0, time.perf_counter() - w0
    gauss, wts = np.polynomial.legendre.leggauss(32)
    edges = np.linspace(0.0, L, 65)  # composite Gauss: the "tip" mode varies on λ ≪ L
    xq = (0.5 * (edges[:-1, None] + edges[1:, None])
          + 0.5 * (edges[1:, None] - edges[:-1, None]) * gauss).ravel()
    wq = (0.5 * (edges[1:, None] - edges[:-1, None]) * wts).ravel()
    # half model: the full model's work is twice; energy ½K∫v² = full work / 2
    K_T = [2.0 * w / float(np.sum(wq * shape(xq) ** 2)) for w, shape in zip(works, shapes,
                                                                             strict=False)]
    method = choose_method(solver, nu, K.shape[0])
    run = {"n_elements": int(m.nelements), "n_unknowns": int(K.shape[0]), "iterations": iters,
           "solver": method,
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
    solver: str = "auto",
) -> list[GelFoundation]:
    """:func:`gel_foundation` for several lateral ``modes`` ((mode, decay_length) pairs) of
    one gel and tunnel: the modes not in the cache share one mesh, assembly and LU
    (or AMG hierarchy) (one solve each, and one axial solve), and each is cached under the
    key :func:`gel_foundation` would use.  The times recorded are those of the shared run.
    ``solver``: the linear solve (:data:`tissue.gel_fe.solver.METHODS`; "auto", the sparse
    LU below ν = 1/2, by default)."""
    _check_inputs(E, nu, d, L)
    if solver not in METHODS:
        raise ValueError(f"solver = {solver!r}: must be one of {METHODS}")
    shapes = [mode_shape(mode, L, lam) for mode, lam in modes]
    keys = [cache_key(nu, d, L, mode, lam, block, mesh, solver) for mode, lam in modes]
    paths = [cache_path(cache_dir, k) if cache_dir is not None else None for k in keys]
    recs: list[dict | None] = [read_cache(p, k) for p, k in zip(paths, keys, strict=True)]
    todo = [i for i, r in enumerate(recs) if r is None]
    if todo:
        K_T, k_a, run = _solve_modes(nu, d, L, [shapes[i] for i in todo], block, mesh, solver)
        for i, kt in zip(todo, K_T, strict=True):
            recs[i] = {"K_T_per_E": kt, "k_a_per_E": k_a, **run, "key": keys[i]}
            if paths[i] is not None:
                write_cache(paths[i], recs[i])
    return [GelFoundation(E * r["K_T_per_E"], E * r["k_a_per_E"], E, nu, d, L, mode,
                          r["n_elements"], r["n_unknowns"], r["solve_cpu_s"], r["solve_wall_s"],
                          cached=i not in todo, settings=keys[i])
            for i, (r, (mode, _)) in enumerate(zip(recs, modes, strict=True))]


def is_cached(nu: float, d: float, L: float, *, mode: str = "uniform",
              decay_length: float | None = None, block: Block = GEL_BLOCK,
              mesh: MeshSettings = GEL_MESH, cache_dir=None) -> bool:
    """True if :func:`gel_foundation` with these inputs would read its cache, not solve."""
    if cache_dir is None:
        return False
    key = cache_key(nu, d, L, mode, decay_length, block, mesh)
    return read_cache(cache_path(cache_dir, key), key) is not None  # a damaged entry: False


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
