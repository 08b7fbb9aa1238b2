"""TEAM Problem 13's geometry, coil and section fluxes (see :mod:`fem.benchmarks.team13`).

Geometry (origin at the plate's centre, z up the coil's axis; mm): plate |x| ≤ 1.6,
|y| ≤ 25, |z| ≤ 63.2; the channel at x > 0 spans 15 ≤ y ≤ 65 with flanges
2.1 ≤ x ≤ 122.1, 60 ≤ |z| ≤ 63.2, web 122.1 ≤ x ≤ 125.3, |z| ≤ 60, and the corner block
between them; the other channel is its image under (x, y) → (−x, −y); the coil: inner
150 × 150 (R25), outer 200 × 200 (R50), |z| ≤ 50, in the air.

Section averages (:func:`section_flux`): a search coil wound round a part reads the flux
through its cross-section, so the value reported is the flux along the part (+z up the
plate, +x out along the flange, −z down the web, for positive ampere-turns) divided by the
section's area. P1's B is constant per element and its normal component jumps across
element faces, so the flux through a plane cut through the elements is not conserved
from plane to plane (at the channel's corner, where the flux turns, plane cuts of a
coarse mesh had lost 14 % of it by the web's face). The flux is therefore taken across one layer of
elements — −∫ B·∇χ dV with χ the P1 function that is 1 upstream of the section and 0
downstream — the average of the plane fluxes over that layer, which the discrete
solution does conserve (the node-patch balance its weak form imposes). The flange, the
corner block and the web are separate volumes of the mesh, so a section at a part's end
(positions 8, 18, 19) reads the part's own layer. SI units.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fem.sources.coils import Winding

__all__ = [
    "PART_DIRECTION",
    "STEEL_PARTS",
    "TABLE3_POINTS_MM",
    "Team13Geometry",
    "locate",
    "plane_section_flux",
    "section_flux",
    "team13_winding",
]

MM = 1e-3
#: Table 3's four points (mm): in the flange at the gap's corner, in the gap, on the
#: plate's face near its top and half way up.
TABLE3_POINTS_MM = ((2.2, 15.1, 60.1), (2.0, 14.9, 50.9), (1.5, 0.0, 55.0), (1.5, 0.0, 25.0))
#: The channel's blocks (each its own volume, so every section's layer is the part's own).
STEEL_PARTS = ("flange", "corner", "web")
#: Direction of the flux along each part (positive ampere-turns).
PART_DIRECTION = {"plate": (2, 1.0), "flange": (0, 1.0), "web": (2, -1.0)}


def team13_winding(ampere_turns: float) -> Winding:
    """The benchmark's racetrack coil (module doc), ``ampere_turns`` A."""
    return Winding(
        inner_size=(150 * MM, 150 * MM),
        outer_size=(200 * MM, 200 * MM),
        inner_radius=25 * MM,
        outer_radius=50 * MM,
        height=100 * MM,
        ampere_turns=ampere_turns,
        centre=(0.0, 0.0, 0.0),
        axis="z",
        name="team13.coil",
    )


@dataclasses.dataclass(frozen=True)
class Team13Geometry:
    """The steel and the air box (m; defaults: the problem statement).

    thickness : of the plate and the channels; gap : plate to flange tip; plate_half_y,
    half_height : of the plate (and of the channels); channel_y : the channel's y range
    (x > 0); channel_inner : the flange's length inside the web; box_half : the air box's
    half width in x and y; box_top : its top (the bottom is the plane z = 0)."""

    thickness: float = 3.2 * MM
    gap: float = 0.5 * MM
    plate_half_y: float = 25 * MM
    half_height: float = 63.2 * MM
    channel_y: tuple[float, float] = (15 * MM, 65 * MM)
    channel_inner: float = 120 * MM
    box_half: float = 250 * MM
    box_top: float = 250 * MM

    def __post_init__(self):
        t, g = self.thickness, self.gap
        y0, y1 = self.channel_y
        checks = [
            (t > 0 and g > 0, "thickness and gap must be > 0"),
            (0 < y0 < self.plate_half_y < y1, "need 0 < channel_y[0] < plate_half_y < y1"),
            (self.half_height > 2 * t, "half_height must exceed twice the thickness"),
            (self.channel_inner > t, "channel_inner must exceed the thickness"),
            (self.box_half > self.web_x[1] and self.box_half > y1, "air box must hold the steel"),
            (self.box_top > self.half_height, "box_top must exceed half_height"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"team13.geometry: {msg}")

    @property
    def flange_x(self) -> tuple[float, float]:
        x0 = 0.5 * self.thickness + self.gap
        return x0, x0 + self.channel_inner + self.thickness

    @property
    def web_x(self) -> tuple[float, float]:
        x1 = 0.5 * self.thickness + self.gap + self.channel_inner + self.thickness
        return x1 - self.thickness, x1

    @property
    def flange_z(self) -> tuple[float, float]:
        return self.half_height - self.thickness, self.half_height

    def part_box(self, part: str) -> np.ndarray:
        """(3, 2) lower/upper bounds (m) of ``part`` (the channel at x > 0; z ≥ 0): the
        plate, the flange (from its tip to the web's inner face), the web (from z = 0 to the
        flange's underside) and the corner block where the two meet."""
        t, h = self.thickness, self.half_height
        if part == "plate":
            return np.array([[-t / 2, t / 2], [-self.plate_half_y, self.plate_half_y], [0, h]])
        if part == "flange":
            return np.array([(self.flange_x[0], self.web_x[0]), self.channel_y, self.flange_z])
        if part == "corner":
            return np.array([self.web_x, self.channel_y, self.flange_z])
        if part == "web":
            return np.array([self.web_x, self.channel_y, (0.0, self.flange_z[0])])
        raise ValueError(f"part = {part!r}: must be plate, flange, corner or web")


def _volumes(mesh, elements: np.ndarray) -> np.ndarray:
    P = mesh.p[:, mesh.t[:, elements]]
    d = P[:, 1:] - P[:, :1]
    return np.abs(np.einsum("ik,ik->k", np.cross(d[:, 0], d[:, 1], axis=0), d[:, 2])) / 6


def section_flux(mesh, geometry: Team13Geometry, field_B, part: str, coord: float,
                 image: bool = False, G: np.ndarray | None = None, intorder: int = 1) -> float:
    """The flux (Wb) through ``part``'s section at ``coord`` (z for plate and web, x for the
    flange; m) in its direction of flow, divided by the section's area: the section-average
    flux density (T).

    Computed as the flux across one layer of the part's elements (module doc): with χ the
    P1 function equal to 1 at the part's nodes upstream of the section and 0 downstream,
    Φ = −∫ B·∇χ dV over the part's elements (the average of the plane sections' fluxes
    over the layer, which the discrete solution conserves from layer to layer). A section
    on an end of the part is moved 1 µm inside it, so the layer is the part's own.
    ``field_B(elements, points) -> (k, 3)`` T. image : the channel at x < 0 (the 180°
    image about the axis) instead of the one at x > 0. G : the mesh's P1 shape gradients
    (:func:`fem.fields.shape_gradients`, e.g. an ``IronProblem``'s ``G``; computed if
    not given). intorder : the quadrature of the layer's integral (1, the centroid, for P1's
    constant B; the iron's, :data:`fem.iron.magnetostatics.IRON_INTORDER`, for P2's, so the
    layer's flux is the one its weak form conserves)."""
    from fem.fields import p1_gradient, shape_gradients

    if G is None:
        from skfem import Basis, ElementTetP1

        G = shape_gradients(Basis(mesh, ElementTetP1(), intorder=1))

    axis, sign = PART_DIRECTION[part]
    box = geometry.part_box(part)
    lo, hi = box[axis]
    if not lo - 1e-9 <= coord <= hi + 1e-9:
        raise ValueError(f"{part} section at {coord / MM:g} mm: outside [{lo / MM:g}, {hi / MM:g}]")
    c = float(np.clip(coord, lo + 1e-6, hi - 1e-6))
    els = mesh.subdomains[part]
    cen = mesh.p[:, mesh.t[:, els]].mean(axis=1)
    if part != "plate":
        els = els[(cen[0] < 0) == image]
    rot = -1.0 if image and axis < 2 else 1.0  # the image's x and y run the other way
    s_nodes = sign * rot * mesh.p[axis]
    chi = (s_nodes <= sign * c).astype(float)  # the image section sits at rot * c
    grad = p1_gradient(G, mesh.t, chi, els)
    keep = np.any(grad != 0, axis=1)
    els, grad = els[keep], grad[keep]
    if not len(els):
        raise ValueError(f"{part} section at {coord / MM:g} mm: no element layer found")
    width = np.diff(box[1])[0]
    thick = np.diff(box[2 if part == "flange" else 0])[0]
    if intorder == 1:
        cen = mesh.p[:, mesh.t[:, els]].mean(axis=1).T
        B = np.asarray(field_B(els, cen))
        return float(-np.sum(_volumes(mesh, els) * np.einsum("ki,ki->k", B, grad))
                     / (width * thick))
    from skfem import Basis, ElementTetP1

    q = Basis(mesh, ElementTetP1(), elements=els, intorder=intorder)
    X = np.asarray(q.global_coordinates())  # (3, k, nq)
    nq = X.shape[2]
    B = np.asarray(field_B(np.repeat(els, nq), X.transpose(1, 2, 0).reshape(-1, 3)))
    dx = np.asarray(q.dx).reshape(-1)
    return float(-np.sum(dx * np.einsum("ki,ki->k", B, np.repeat(grad, nq, axis=0)))
                 / (width * thick))


def locate(mesh, points: np.ndarray, tree=None) -> np.ndarray:
    """The element (k,) holding each of ``points`` (k, 3) m, by the nearest element
    centroids (10, then 40, 160, 640 of them for the points not yet found). scikit-fem's
    ``element_finder`` falls back to testing every element for every point when one point
    is not among its 10 nearest, which on a 10⁵-element mesh needs gigabytes; this does not.
    tree : a ``scipy.spatial.cKDTree`` of the centroids (reused across calls). Raises
    ``ValueError`` for a point outside the mesh."""
    from scipy.spatial import cKDTree

    if tree is None:
        tree = cKDTree(mesh.p[:, mesh.t].mean(axis=1).T)
    mapping = mesh.mapping()
    P = np.asarray(points, float).T
    out = -np.ones(P.shape[1], int)
    todo = np.arange(P.shape[1])
    for k in (10, 40, 160, 640):
        if not len(todo):
            break
        ix = tree.query(P[:, todo].T, min(k, mesh.t.shape[1]))[1].reshape(len(todo), -1)
        for j in range(ix.shape[1]):
            if not len(todo):
                break
            e = ix[:, j]
            X = mapping.invF(P[:, todo][:, :, None], tind=e)[:, :, 0]
            ok = (X >= -1e-10).all(axis=0) & (1 - X.sum(axis=0) >= -1e-10)
            out[todo[ok]] = e[ok]
            todo, ix = todo[~ok], ix[~ok]
    if len(todo):
        raise ValueError(f"locate: {len(todo)} points outside the mesh")
    return out


def plane_section_flux(mesh, geometry: Team13Geometry, field_B, part: str, coord: float,
                       n: tuple[int, int] = (16, 200), tree=None) -> float:
    """The cross-check of :func:`section_flux`: the component of B along ``part`` averaged
    over the plane section at ``coord`` (m; clipped 10 µm inside the part's ends), by the
    midpoint rule on ``n`` = (across the thickness, across the width) cells, the field
    evaluated pointwise in the element holding each point (T). On a plane cut the
    discrete flux is not conserved from plane to plane (module doc); where the flux runs
    along the part the two should agree closely. The channel at x > 0."""
    axis, sign = PART_DIRECTION[part]
    box = geometry.part_box(part)
    lo, hi = box[axis]
    c = float(np.clip(coord, lo + 1e-5, hi - 1e-5))
    thick = 2 if part == "flange" else 0
    a = box[thick, 0] + (np.arange(n[0]) + 0.5) / n[0] * np.diff(box[thick])[0]
    b = box[1, 0] + (np.arange(n[1]) + 0.5) / n[1] * np.diff(box[1])[0]
    A, W = np.meshgrid(a, b, indexing="ij")
    P = np.zeros((A.size, 3))
    P[:, axis], P[:, thick], P[:, 1] = c, A.ravel(), W.ravel()
    B = np.asarray(field_B(locate(mesh, P, tree), P))
    return float(sign * B[:, axis].mean())
