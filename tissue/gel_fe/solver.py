"""The mixed u–p (Taylor–Hood P2/P1) system of linear elasticity per unit E and its solve
with held unknowns: a sparse LU on a nested-dissection order (the default), or MINRES
preconditioned by smoothed-aggregation AMG and the lumped pressure mass. SI units.

Both are bit-reproducible: METIS orders with a fixed seed (:data:`METIS_SEED`); pyamg
estimates the spectral radius that smooths its prolongator by Arnoldi from a random start
vector drawn from NumPy's global generator, so two identical solves used to give K_T
differing in the 7th digit; the hierarchy is now built with that generator seeded
(:data:`AMG_SEED`) and its state restored afterwards.
"""

from __future__ import annotations

import contextlib

import numpy as np

__all__ = ["AMG_SEED", "DIRECT_MAX_UNKNOWNS", "MAXITER", "METHODS", "RTOL", "choose_method",
           "mixed_system", "nested_dissection", "pressure_mass", "rigid_modes",
           "seeded_global_rng", "solve_dirichlet"]

#: Seed of NumPy's global generator while pyamg builds a hierarchy (the module's text says why).
AMG_SEED = 2014


@contextlib.contextmanager
def seeded_global_rng(seed: int = AMG_SEED):
    """Within the block NumPy's global generator starts from ``seed``; its state before the
    block is restored after it (the caller's random numbers are left as they were)."""
    state = np.random.get_state()  # noqa: NPY002 - pyamg draws from the legacy global one
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def _moduli(nu: float) -> tuple[float, float]:
    """(G, 1/λ) per unit E; 1/λ = 0 at ν = 1/2."""
    return 0.5 / (1.0 + nu), (1.0 + nu) * (1.0 - 2.0 * nu) / nu


def mixed_system(mesh, nu: float):
    """Block matrix of the u–p problem per unit E, its bases and the u-unknown count."""
    from scipy.sparse import bmat
    from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementVector, asm
    from skfem.helpers import ddot, div, sym_grad

    mu, inv_lam = _moduli(nu)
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
    M = pressure_mass(pb)
    K = bmat([[A, -B.T], [-B, -inv_lam * M]], format="csr")
    return K, ub, pb


def rigid_modes(ub, rows: np.ndarray) -> np.ndarray:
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


#: MINRES tolerance (relative residual) of the u–p solve (``method = "minres"``).
RTOL = 1e-10
MAXITER = 5000
#: The methods :func:`solve_dirichlet` takes: "auto" (the default, :func:`choose_method`),
#: the sparse LU, or preconditioned MINRES.
METHODS = ("auto", "direct", "minres")
#: Above this many unknowns "auto" takes MINRES: the LU's factor grows faster than the
#: system (1.2·10⁸ entries, 1.5 GB, at 96k unknowns), so a refined mesh would not fit.
DIRECT_MAX_UNKNOWNS = 250_000
#: METIS's seed for the nested-dissection ordering (the ordering, and so the factor's
#: rounding, is then the same on every run).
METIS_SEED = 2014
#: Largest relative residual a direct solve may leave before it is an error.
DIRECT_RESIDUAL = 1e-9


def choose_method(method: str, nu: float, n_unknowns: int) -> str:
    """The solve ``method`` stands for: "auto" is the sparse LU below ν = 1/2 and up to
    :data:`DIRECT_MAX_UNKNOWNS` unknowns, else MINRES; the others are themselves."""
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: must be one of {METHODS}")
    if method != "auto":
        return method
    return "direct" if nu < 0.5 and n_unknowns <= DIRECT_MAX_UNKNOWNS else "minres"


def nested_dissection(matrix) -> np.ndarray:
    """METIS's fill-reducing nested-dissection order of a structurally symmetric sparse
    matrix (its graph without the diagonal): a permutation of its rows."""
    import pymetis
    from scipy.sparse import csr_matrix

    coo = matrix.tocoo()
    off = coo.row != coo.col
    graph = csr_matrix((np.ones(int(off.sum()), dtype=np.int8), (coo.row[off], coo.col[off])),
                       shape=matrix.shape)
    # METIS returns (perm, iperm): row i of the reordered matrix is row perm[i]
    perm, _ = pymetis.nested_dissection(pymetis.CSRAdjacency(graph.indptr, graph.indices),
                                        options=pymetis.Options(seed=METIS_SEED))
    return np.asarray(perm, dtype=np.int64)


def _direct(Kff, nu: float):
    """x = solve(b) for the held system: SuperLU on METIS's nested-dissection order.

    Below ν = 1/2 the u–p matrix is quasi-definite (A positive definite, −M/λ negative
    definite), so every symmetric order factors without pivoting and the diagonal pivots
    are kept (no fill from pivoting).  At ν = 1/2 the pressure block is zero: SuperLU's
    threshold pivoting then took 204 CPU s and 7 GB on the default tunnel, against 67 s
    for MINRES, so "auto" takes MINRES there."""
    from scipy.sparse.linalg import splu

    if not nu < 0.5:
        raise ValueError(f"nu = {nu!r}: the direct solve needs nu < 0.5 (use 'minres')")
    perm = nested_dissection(Kff)
    lu = splu(Kff[perm][:, perm].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})

    def solve(b):
        x = np.empty_like(b)
        x[perm] = lu.solve(b[perm])
        res = np.linalg.norm(Kff @ x - b) / max(np.linalg.norm(b), np.finfo(float).tiny)
        if not (np.all(np.isfinite(x)) and res < DIRECT_RESIDUAL):
            raise RuntimeError(f"gel FE: the direct solve left a relative residual {res:.1e} "
                               f"(limit {DIRECT_RESIDUAL:.0e})")
        return x, 0

    return solve


def _minres(Kff, ub, pb, nu: float, free_u: np.ndarray):
    """x, iterations = solve(b): MINRES with diag(AMG(A), S) (see :func:`solve_dirichlet`)."""
    import pyamg
    from scipy.sparse.linalg import LinearOperator, minres

    nfu = free_u.size
    with seeded_global_rng():  # its spectral-radius estimate starts from a random vector
        amg = pyamg.smoothed_aggregation_solver(
            Kff[:nfu, :nfu], B=rigid_modes(ub, free_u), symmetry="symmetric",
            strength=("symmetric", {"theta": 0.0}), max_coarse=2000,
        ).aspreconditioner(cycle="V")
    mu, inv_lam = _moduli(nu)
    lumped = np.asarray(pressure_mass(pb).sum(axis=1)).ravel()
    schur = (1.0 / (2.0 * mu) + inv_lam) * lumped

    def apply(r):
        out = np.empty_like(r)
        out[:nfu] = amg @ r[:nfu]
        out[nfu:] = r[nfu:] / schur
        return out

    prec = LinearOperator(Kff.shape, matvec=apply, dtype=float)

    def solve(b):
        count = [0]

        def step(_xk):
            count[0] += 1

        x, info = minres(Kff, b, M=prec, rtol=RTOL, maxiter=MAXITER, callback=step)
        if info != 0 or not np.all(np.isfinite(x)):
            raise RuntimeError(f"gel FE: MINRES did not converge (info = {info}, "
                               f"{count[0]} iterations)")
        return x, count[0]

    return solve


def solve_dirichlet(K, ub, pb, nu: float, dofs: np.ndarray, values: list[np.ndarray],
                    method: str = "auto") -> tuple[list[float], int]:
    """For each prescribed vector ``values[i]`` (u-unknowns, nonzero only on ``dofs``),
    solve with all ``dofs`` held and return xᵀKx (the reactions' work) and the largest
    iteration count (0 for the direct solve).

    ``method = "direct"`` (what "auto" takes below ν = 1/2 on up to
    :data:`DIRECT_MAX_UNKNOWNS` unknowns): one sparse LU of the held
    matrix (SuperLU on METIS's nested-dissection order) for every prescribed vector: the
    discrete solution to rounding, its residual checked. ``"minres"``: MINRES with the
    block-diagonal preconditioner diag(AMG(A), S), where AMG is pyamg's smoothed aggregation
    with the rigid-body modes and S = (1/(2G) + 1/λ)·diag(M), the lumped pressure mass
    matrix scaled as the Schur complement, to a relative residual of :data:`RTOL` (what
    "auto" takes at ν = 1/2); its iteration count does not grow as ν → 1/2, but on the
    tunnel's stretched elements the AMG is weak (about 500 iterations; with the A block
    solved exactly, 19): on the default tunnel (0.38 mm, 150 mm, ν = 0.49; the tip mode and
    the axial one) the two agree to 2·10⁻⁶ and 2·10⁻⁷ in the work, the LU in 21 CPU s
    against MINRES's 67.
    A solver that does not converge is an error, never a number.
    """
    method = choose_method(method, nu, K.shape[0])
    n, n_u = K.shape[0], ub.N
    free = np.setdiff1d(np.arange(n), dofs)
    Kf = K[free]
    Kff = Kf[:, free].tocsr()
    Kfd = Kf[:, dofs].tocsr()
    solve = (_direct(Kff, nu) if method == "direct"
             else _minres(Kff, ub, pb, nu, free[free < n_u]))
    works, iters = [], 0
    for val in values:
        x = np.zeros(n)
        x[: val.size] = val
        sol, count = solve(-(Kfd @ x[dofs]))
        x[free] = sol
        works.append(float(x @ (K @ x)))
        iters = max(iters, count)
    return works, iters


def pressure_mass(pb):
    from skfem import BilinearForm, asm

    @BilinearForm
    def mass(p, q, w):
        return p * q

    return asm(mass, pb)
