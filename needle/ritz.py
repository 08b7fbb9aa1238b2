"""Hermite-cubic Rayleigh–Ritz pieces: shapes, element matrices and load vectors.

A transverse deflection on ``[0, l]`` is discretised by ``n`` equal Hermite-cubic
elements (C¹: a value and a slope per node). ``n = 2`` is the paper's two-piece
function of Eq. (11). The base node is clamped (v = v' = 0), so the unknowns are
``q = [v_1, v_1', ..., v_n, v_n']`` (m, rad). SI units throughout.

Reference shapes (the previous needle shape, the tunnel cut by the tip) are
:class:`Shape` objects: piecewise cubics given per segment by end values and
slopes, with no continuity required between segments (a kinked tunnel is allowed).
Energies against them are integrated exactly (Gauss–Legendre on the merged
breakpoints: the integrands are piecewise polynomials of degree ≤ 6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Shape",
    "bending_matrix",
    "foundation_matrix",
    "hermite",
    "load_vectors",
    "point_vector",
    "polyline_load",
    "polyline_operator",
]

_GX, _GW = np.polynomial.legendre.leggauss(4)  # exact to degree 7
_IDX4 = np.arange(4)[None, :]


def hermite(xi: np.ndarray, h: float | np.ndarray, der: int = 0) -> np.ndarray:
    """Hermite cubic shape functions on an element of length ``h``.

    xi : array (m,), local coordinate in [0, 1]; h : m. ``der`` = 0, 1 or 2 (d/dx^der).
    Returns array (m, 4): functions for (v_a, v_a', v_b, v_b').
    """
    xi = np.asarray(xi, float)
    out = np.empty(xi.shape + (4,))
    x2 = xi * xi
    if der == 0:
        x3 = x2 * xi
        out[..., 2] = 3 * x2 - 2 * x3
        out[..., 0] = 1 - out[..., 2]
        out[..., 1] = h * (xi - 2 * x2 + x3)
        out[..., 3] = h * (x3 - x2)
    elif der == 1:
        out[..., 0] = (6 * x2 - 6 * xi) / h
        out[..., 1] = 1 - 4 * xi + 3 * x2
        out[..., 2] = -out[..., 0]
        out[..., 3] = 3 * x2 - 2 * xi
    elif der == 2:
        out[..., 0] = (12 * xi - 6) / h**2
        out[..., 1] = (6 * xi - 4) / h
        out[..., 2] = -out[..., 0]
        out[..., 3] = (6 * xi - 2) / h
    else:
        raise ValueError("der must be 0, 1 or 2")
    return out


@dataclass(frozen=True)
class Shape:
    """Piecewise-cubic curve v(x): segment k spans [xa[k], xb[k]] with end values/slopes.

    All arrays shape (m,): xa, xb in m (contiguous, increasing), va, vb in m, ta, tb in rad.
    """

    xa: np.ndarray
    xb: np.ndarray
    va: np.ndarray
    ta: np.ndarray
    vb: np.ndarray
    tb: np.ndarray

    @staticmethod
    def from_nodes(x: np.ndarray, v: np.ndarray, t: np.ndarray) -> Shape:
        """A C¹ Hermite interpolant through nodes x (n+1,), values v and slopes t."""
        return Shape(x[:-1], x[1:], v[:-1], t[:-1], v[1:], t[1:])

    @property
    def length(self) -> float:
        return float(self.xb[-1])

    @property
    def breaks(self) -> np.ndarray:
        return np.append(self.xa, self.xb[-1])

    def __call__(self, x: np.ndarray, der: int = 0) -> np.ndarray:
        """v (der=0), v' or v'' at points x (array, m), 0 ≤ x ≤ length."""
        x = np.atleast_1d(np.asarray(x, float))
        k = np.clip(np.searchsorted(self.xb, x, side="left"), 0, len(self.xb) - 1)
        h = self.xb[k] - self.xa[k]
        xi = np.clip((x - self.xa[k]) / h, 0.0, 1.0)
        basis = hermite(xi, h, der)
        coef = np.stack((self.va[k], self.ta[k], self.vb[k], self.tb[k]), axis=-1)
        return np.einsum("ij,ij->i", basis, coef)

    def tip(self) -> tuple[float, float]:
        """(value m, slope rad) at the far end."""
        return float(self.vb[-1]), float(self.tb[-1])

    def extended(self, x_end: float, v_end: float, t_end: float) -> Shape:
        """This shape plus one segment from its end to ``x_end`` reaching (v_end, t_end).

        The new segment starts from the last segment's end value; its start slope is
        ``t_end`` (a straight segment when v_end = v_tip + t_end·Δx), so a kink is allowed.
        """
        v0 = self.vb[-1]
        return Shape(
            np.append(self.xa, self.xb[-1]), np.append(self.xb, x_end),
            np.append(self.va, v0), np.append(self.ta, t_end),
            np.append(self.vb, v_end), np.append(self.tb, t_end),
        )

    def concat(self, other: Shape) -> Shape:
        return Shape(*(np.concatenate((a, b)) for a, b in zip(
            (self.xa, self.xb, self.va, self.ta, self.vb, self.tb),
            (other.xa, other.xb, other.va, other.ta, other.vb, other.tb), strict=True)))


def _element_bending(h: float) -> np.ndarray:
    return np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                     [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h**3


def _element_mass(h: float) -> np.ndarray:
    hh = h * h
    return h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * hh, 13 * h, -3 * hh],
                               [54, 13 * h, 156, -22 * h], [-13 * h, -3 * hh, -22 * h, 4 * hh]])


def _assemble(ke: np.ndarray, n: int) -> np.ndarray:
    full = np.zeros((2 * n + 2, 2 * n + 2))
    for e in range(n):
        full[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
    return full[2:, 2:]  # clamped base


def bending_matrix(length: float, n: int, ei: float) -> np.ndarray:
    """∫ EI N_i'' N_j'' dx on n equal elements over [0, length], base clamped. (2n, 2n), N/m·…"""
    return ei * _assemble(_element_bending(length / n), n)


def foundation_matrix(length: float, n: int, k: float) -> np.ndarray:
    """∫ k N_i N_j dx (Winkler foundation of modulus k, N/m²), base clamped. (2n, 2n)."""
    return k * _assemble(_element_mass(length / n), n)


def _basis_at(x: np.ndarray, length: float, n: int, der: int) -> tuple[np.ndarray, np.ndarray]:
    """Global free-DOF indices (m, 4) and values (m, 4) of the basis at points x."""
    h = length / n
    s = x / h
    e = np.minimum(s.astype(int), n - 1)  # x in [0, length]
    vals = hermite(s - e, h, der)
    idx = 2 * e[:, None] + _IDX4 - 2  # minus the clamped base DOFs
    return idx, vals


def point_vector(length: float, n: int, x: np.ndarray, der: int = 0) -> np.ndarray:
    """Rows (m, 2n): the basis functions (or derivative ``der``) at points x (m,)."""
    x = np.atleast_1d(np.asarray(x, float))
    idx, vals = _basis_at(x, length, n, der)
    out = np.zeros((x.size, 2 * n + 2))
    out[np.arange(x.size)[:, None], idx + 2] = vals  # put_along_axis without its checks
    return out[:, 2:]


def _quadrature(length: float, n: int, *shapes: Shape) -> tuple[np.ndarray, np.ndarray]:
    pts = [np.linspace(0.0, length, n + 1)] + [s.breaks for s in shapes]
    br = np.unique(np.clip(np.concatenate(pts), 0.0, length))
    a, b = br[:-1], br[1:]
    keep = b - a > 1e-15 * length
    a, b = a[keep], b[keep]
    half = 0.5 * (b - a)
    x = (0.5 * (a + b))[:, None] + half[:, None] * _GX[None, :]
    w = half[:, None] * _GW[None, :]
    return x.ravel(), w.ravel()


def _merged_gauss(length: float, n: int, breaks: np.ndarray, gx: np.ndarray, gw: np.ndarray):
    nodes = (length / n) * np.arange(n + 1)
    br = np.sort(np.concatenate((nodes, breaks)))  # breaks must lie in [0, length]
    a, b = br[:-1], br[1:]
    keep = b - a > 1e-12 * length
    a, b = a[keep], b[keep]
    half = 0.5 * (b - a)
    x = (0.5 * (a + b))[:, None] + half[:, None] * gx[None, :]
    return x.ravel(), (half[:, None] * gw[None, :]).ravel()


_G3X, _G3W = np.polynomial.legendre.leggauss(3)  # exact to degree 5: cubic × linear


def polyline_operator(length: float, n: int, xs: np.ndarray) -> np.ndarray:
    """G (2n, m) with ∫ N_j r dx = (G @ ys)_j for the continuous polyline r through
    (xs, ys) covering [0, length]: the integral is linear in the vertex heights ys, and G
    depends on the geometry (length, n, xs) alone. Exact (Gauss on merged breakpoints)."""
    xs = np.asarray(xs, float)
    x, w = _merged_gauss(length, n, xs, _G3X, _G3W)
    idx, vals = _basis_at(x, length, n, 0)
    # r(x) = (1 − t)·y_a + t·y_{a+1} on the polyline segment a holding x
    a = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, xs.size - 2)
    t = (x - xs[a]) / (xs[a + 1] - xs[a])
    wv = w[:, None] * vals
    g = np.zeros((2 * n + 2, xs.size))
    rows = (idx + 2).ravel()
    np.add.at(g, (rows, np.repeat(a, 4)), (wv * (1.0 - t)[:, None]).ravel())
    np.add.at(g, (rows, np.repeat(a + 1, 4)), (wv * t[:, None]).ravel())
    return g[2:]


def polyline_load(length: float, n: int, k: float, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """b_j = ∫ k N_j r dx for a continuous polyline r through (xs, ys) covering [0, length].

    k : N/m²; xs, ys : (m,) m. Returns (2n,) N: k·G·ys with G of :func:`polyline_operator`.
    """
    return k * (polyline_operator(length, n, xs) @ np.asarray(ys, float))


def load_vectors(length: float, n: int, ei: float, bend_ref: Shape | None, k: float,
                 tissue_ref: Shape | None) -> np.ndarray:
    """b_j = ∫ EI N_j'' r_b'' dx + ∫ k N_j r_t dx over [0, length] (N), shape (2n,).

    bend_ref r_b and tissue_ref r_t must cover [0, length]; None means zero.
    """
    b = np.zeros(2 * n + 2)
    for ref, coef, der in ((bend_ref, ei, 2), (tissue_ref, k, 0)):
        if ref is None or coef == 0.0:
            continue
        x, w = _quadrature(length, n, ref)
        idx, vals = _basis_at(x, length, n, der)
        r = ref(x, der)
        np.add.at(b, idx + 2, coef * (w * r)[:, None] * vals)
    return b[2:]
