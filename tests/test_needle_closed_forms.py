"""The needle model against closed forms: cantilevers (tissue off) and Hetényi's beam on a
Winkler foundation for the N-element basis."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from needle import ModelOptions, PointLoads, Tissue, section, simulate
from needle.ritz import bending_matrix, foundation_matrix, point_vector

E = 190e9
D = 0.38e-3
L = 0.15
OFF = Tissue(stiffness=0.0, youngs_modulus=22.29e3, poisson_ratio=0.49, rupture_toughness=0.0)


def _opts(**kw) -> ModelOptions:
    base = dict(
        youngs_modulus=E,
        cut_angle=0.75,
        cut_angle_unit="deg",
        depth=L,
        increment=L / 3,
        basis="n_element",
        n_elements=10,
        axial_tissue="none",
    )
    base.update(kw)
    return ModelOptions(**base)


#: Both bases hold the exact cantilever solution of a point load without foundation (cubic
#: Hermite elements reproduce the piecewise-cubic deflection; the two-piece basis is cubic
#: on each side of the load): the error is round-off, measured 2e-13 at worst (N = 10).
CANTILEVER_RTOL = 1e-9


@pytest.mark.parametrize("basis", ["two_piece", "n_element"])
def test_cantilever_tip_load(basis):
    force = 2e-3
    res = simulate(D, 0.0, OFF, _opts(basis=basis), actuation=PointLoads((force,), (0.0,)))
    ei = section(D, E)[0]
    for depth, tip in zip(res.depths, res.tip_deflection, strict=True):
        assert tip == pytest.approx(force * depth**3 / (3 * ei), rel=CANTILEVER_RTOL)


@pytest.mark.parametrize(("basis", "n", "frac"), [("two_piece", 2, 0.5), ("n_element", 10, 0.3)])
def test_cantilever_point_load_at_a(basis, n, frac):
    force = -3e-3
    dist = (1 - frac) * L  # load at a = frac·L from the base
    res = simulate(
        D,
        0.0,
        OFF,
        _opts(basis=basis, n_elements=n, increment=L),
        actuation=PointLoads((force,), (dist,)),
    )
    ei = section(D, E)[0]
    a = frac * L
    assert res.tip_deflection[-1] == pytest.approx(
        force * a**2 * (3 * L - a) / (6 * ei), rel=CANTILEVER_RTOL
    )


def hetenyi_tip(force: float, length: float, ei: float, k: float) -> float:
    """Tip deflection of a clamped–free beam on a Winkler foundation under a tip load (exact)."""
    lam = (k / (4 * ei)) ** 0.25

    def rows(x):
        # w = e^{λx}(A cos λx + B sin λx) + e^{−λx}(C cos λx + D sin λx); derivatives 0..3
        out = []
        for s in (1.0, -1.0):
            for trig in ("cos", "sin"):
                z = complex(s * lam, lam)  # e^{(s+i)λx}: real/imag parts give cos/sin terms
                vals = [(z**p * np.exp(z * x)) for p in range(4)]
                out.append([v.real if trig == "cos" else v.imag for v in vals])
        return np.array(out).T  # (4 derivatives, 4 constants)

    r0, rl = rows(0.0), rows(length)
    mat = np.array([r0[0], r0[1], rl[2], rl[3]])
    rhs = np.array([0.0, 0.0, 0.0, -force / ei])
    coef = np.linalg.solve(mat, rhs)
    return float(rl[0] @ coef)


def test_hetenyi_reference_limits():
    """The closed form itself: cantilever for k → 0, semi-infinite 2Fλ/k for a long beam."""
    ei = section(D, E)[0]
    assert hetenyi_tip(1e-3, L, ei, 1e-6) == pytest.approx(1e-3 * L**3 / (3 * ei), rel=1e-6)
    k = 4830.0
    lam = (k / (4 * ei)) ** 0.25
    assert hetenyi_tip(1e-3, 0.5, ei, k) == pytest.approx(2 * 1e-3 * lam / k, rel=1e-6)


#: Hermite elements on a foundation converge as h⁴ in the tip deflection. Measured relative
#: errors: N = 16: 1.9e-4, N = 32: 1.24e-5, N = 64: 7.8e-7; each bound below is about 5×
#: the measured error, so a lost order (h³ would give ~1e-3 at N = 16) fails.
HETENYI_RTOL = {16: 1e-3, 32: 6e-5}


def _hetenyi_error(n: int) -> float:
    ei = section(D, E)[0]
    k = 4830.0
    force = 1e-2
    kmat = bending_matrix(L, n, ei) + foundation_matrix(L, n, k)
    q = np.linalg.solve(kmat, force * point_vector(L, n, np.array([L]))[0])
    return abs(q[-2] / hetenyi_tip(force, L, ei, k) - 1.0)


@pytest.mark.parametrize("n", sorted(HETENYI_RTOL))
def test_hetenyi_n_element(n):
    assert _hetenyi_error(n) < HETENYI_RTOL[n]


def test_hetenyi_n_element_converges_at_fourth_order():
    errors = [_hetenyi_error(n) for n in (16, 32, 64)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 4.0, atol=0.1)


def test_two_pieces_miss_the_hetenyi_tolerance():
    """Two pieces over 150 mm vs the ≈ 20 mm decay length: the tip compliance misses 2 %."""
    ei = section(D, E)[0]
    k = 4830.0
    assert (4 * ei / k) ** 0.25 < L / 4  # decay length 1/λ ≈ 20 mm, well inside the needle
    kmat = bending_matrix(L, 2, ei) + foundation_matrix(L, 2, k)
    q = np.linalg.solve(kmat, point_vector(L, 2, np.array([L]))[0])
    assert abs(q[-2] / hetenyi_tip(1.0, L, ei, k) - 1) > 0.02


def test_rupture_work_does_not_move_the_tip():
    """W_R acts on u only: sub-step 2 decouples u from v, so its sign cannot matter."""
    tissue = dataclasses.replace(OFF, stiffness=4830.0, rupture_toughness=143.4)
    base = simulate(D, 10e-3, tissue, _opts(increment=5e-3))
    other = simulate(D, 10e-3, tissue, _opts(increment=5e-3, rupture_work="printed"))
    np.testing.assert_allclose(other.tip_deflection, base.tip_deflection, rtol=1e-9)
    assert not np.allclose(other.rupture_length, base.rupture_length)


@pytest.mark.parametrize("k_ax", [0.0, 12.0])
def test_condensed_substep1_equals_the_kkt_system(k_ax):
    """The fast elimination of (c0, c1, λ) solves the same KKT system of sub-step 1."""
    from needle.insertion import _substep1, _substep1_condensed

    rng = np.random.default_rng(0)
    n, length = 6, 0.08
    ei = section(D, E)[0]
    k = bending_matrix(length, n, ei) + foundation_matrix(length, n, 4830.0)
    b = rng.normal(size=2 * n) * 1e-4
    tan_t, p_ins, g_tip, ea = 0.3, 1e-2, 1e-4, section(D, E)[1]
    q, q_tip, p_tip, adv = _substep1(k, b, tan_t, k_ax, ea, length, p_ins, g_tip)
    z, w, _, q2, p2, adv2 = _substep1_condensed(k, b, None, tan_t, k_ax, length, p_ins, g_tip)
    np.testing.assert_allclose(z + q2 * w, q, rtol=1e-7, atol=1e-15)
    assert (q2, p2) == pytest.approx((q_tip, p_tip), rel=1e-7)
    assert adv2 == pytest.approx(adv, rel=1e-6)
    # the reaction (P_tip, Q) is normal to the cut direction (1, tanθ)
    assert p2 == pytest.approx(-q2 * tan_t, rel=1e-9)


def test_the_tunnel_load_is_the_integral_of_the_polyline():
    """polyline_load = ∫ k N_j r dx for a kinked polyline r, against a midpoint rule on
    2·10⁵ cells (an independent quadrature; its error is O(h²) ≈ 1e-10 here)."""
    from needle.ritz import polyline_load

    length, n, k = 0.1, 7, 2.5e4
    xs = np.array([0.0, 0.013, 0.02, 0.047, 0.081, length])
    ys = np.array([0.0, -1e-3, 2e-3, 0.5e-3, -4e-3, 3e-3])
    edges = np.linspace(0.0, length, 200_001)
    x = 0.5 * (edges[1:] + edges[:-1])
    rows = point_vector(length, n, x)  # (m, 2n): the free basis functions at x
    ref = k * rows.T @ (np.interp(x, xs, ys) * np.diff(edges))
    np.testing.assert_allclose(polyline_load(length, n, k, xs, ys), ref, rtol=1e-8,
                               atol=1e-10 * np.abs(ref).max())


def test_kept_tunnel_operators_give_the_insertion_computed_afresh(monkeypatch):
    """The tunnel operators kept between insertions (the depth grid's) give the same
    insertion as operators computed afresh at every increment."""
    import needle.insertion as ins

    tis = dataclasses.replace(OFF, stiffness=4.83e3)
    opts = _opts(increment=5e-3, tissue_reference="tunnel")
    kept = simulate(D, 10e-3, tis, opts)
    monkeypatch.setattr(ins, "_CACHED_INCREMENTS", 0)
    fresh = simulate(D, 10e-3, tis, opts)
    np.testing.assert_allclose(kept.tip_deflection, fresh.tip_deflection, rtol=1e-12)
    assert abs(kept.tip_deflection[-1]) > 1e-3
