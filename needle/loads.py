"""Actuation loads for the insertion model: FE fits (Eqs. 18–19), q(s) tables or point loads.

An actuation is a callable ``loads(depth) -> (x, F)``: positions from the needle base
(m, shape (k,)) and transverse forces normal to the needle (N, shape (k,), +y toward the
magnet), evaluated at each increment's depth and applied in sub-step 2.

The FE stage's fits file (``results/loads/fits.json``) is read and validated here: any
problem is a one-line :class:`LoadsError` naming the field. SI units in, SI units out.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["DistributedLoads", "FitLoads", "LoadsError", "PointLoads", "fits_from_document",
           "load_fits"]

#: Depths may exceed the fitted range by this much (m): round-off of mm ↔ m conversions.
DEPTH_TOL = 1e-6

#: Gauss–Legendre points per bin of a q(s) table (exact for a constant q against a Hermite
#: cubic when the bin lies inside one element).
_BIN_GX, _BIN_GW = np.polynomial.legendre.leggauss(2)


class LoadsError(ValueError):
    """The loads file is missing, malformed or does not cover the insertion."""


@dataclass(frozen=True)
class PointLoads:
    """Fixed loads at given distances from the tip, normal to the needle (Fig. 10 study).

    forces : (k,) N, signed (+y); distances_from_tip : (k,) m, ≥ 0. A load whose distance
    exceeds the inserted length acts at the base (where it does no work).
    """

    forces: tuple[float, ...]
    distances_from_tip: tuple[float, ...]

    def __post_init__(self):
        if len(self.forces) != len(self.distances_from_tip):
            raise ValueError("distances_from_tip_mm: needs one entry per force")
        if any(not math.isfinite(d) or d < 0 for d in self.distances_from_tip):
            raise ValueError("distances_from_tip_mm: must be >= 0 mm")

    def __call__(self, depth: float) -> tuple[np.ndarray, np.ndarray]:
        x = np.clip(depth - np.asarray(self.distances_from_tip, float), 0.0, depth)
        return x, np.asarray(self.forces, float)


#: How far (fraction of the fits' deepest depth) a fitted X1 may overshoot the needle's
#: ends, as a linear fit near a peak at the tip does, before the fits are refused.
X1_SLACK = 0.01


def _horner(coef: Sequence[float], x: float) -> float:
    """Σ coef[i] x^i (ascending coefficients) by Horner's rule: the operations of numpy's
    ``Polynomial(coef)(x)`` in the same order (so the same value, bit for bit), without
    building a Polynomial per call (the model evaluates the fits at every increment)."""
    acc = float(coef[-1])
    for c in reversed(coef[:-1]):
        acc = float(c) + acc * x
    return acc


@dataclass(frozen=True)
class FitLoads:
    """Stage-wise polynomial loads of one diameter (the schema of fits.json), SI on output.

    Coefficients are ascending in depth_mm, giving mN (forces) or mm (X1 from the base).
    stage1_F is used for depth < switch_depth (all depths when switch_depth is None);
    stage2_F1 at X1 and stage2_F2 at the tip for depth ≥ switch_depth.
    """

    diameter: float
    depth_range: tuple[float, float]
    switch_depth: float | None
    stage1_F: tuple[float, ...] | None
    stage2_F1: tuple[float, ...] | None
    stage2_F2: tuple[float, ...] | None
    stage2_X1: tuple[float, ...] | None
    #: Deepest solved stage-1 depth (m): stage 1 is held at its value there up to the
    #: switch, not extrapolated (None: no limit).
    stage1_depth_max: float | None = None
    #: What the fitting said of these fits (fits.json's per-diameter ``warnings``): a
    #: residual the polynomial does not follow, a split on a tip load below the noise, ...
    warnings: tuple[str, ...] = ()

    def check_covers(self, first: float, last: float) -> None:
        """Raise LoadsError if the insertion (depths first..last, m) goes deeper than the fits.

        Depths below depth_range[0] are allowed: there the loads ramp linearly from zero at
        zero depth (a needle of no length carries no load) to their fitted values.
        """
        lo, hi = self.depth_range
        if last > hi + DEPTH_TOL or first < 0:
            raise LoadsError(
                f"diameters.{self.diameter * 1e3:.2f}.depth_range_mm = "
                f"[{lo * 1e3:g}, {hi * 1e3:g}]: does not cover the insertion "
                f"{first * 1e3:g}..{last * 1e3:g} mm")

    def stage(self, depth: float) -> int:
        if self.switch_depth is None or depth < self.switch_depth:
            return 1
        return 2

    def __call__(self, depth: float) -> tuple[np.ndarray, np.ndarray]:
        lo = self.depth_range[0]
        ramp = 1.0
        if depth < lo:  # below the fitted range: ramp from zero, no extrapolation
            ramp, depth_eval = depth / lo, lo
        else:
            depth_eval = depth
        mm = depth_eval * 1e3
        if self.stage(depth_eval) == 1:
            if self.stage1_depth_max is not None:
                mm = min(mm, self.stage1_depth_max * 1e3)
            return np.array([depth]), ramp * np.array([_horner(self.stage1_F, mm) * 1e-3])
        x1 = _horner(self.stage2_X1, mm) * 1e-3
        slack = X1_SLACK * self.depth_range[1]
        # The fit is checked at the depth it is evaluated at: below the fitted range (a
        # needle already in stage 2 at the first solved depth) X1 there may lie beyond the
        # shorter needle's tip, where it is clipped with the tip, as a fit within the
        # tolerance is; the ramp scales both loads down to zero at zero depth.
        if not -slack <= x1 <= depth_eval + slack:
            raise LoadsError(
                f"diameters.{self.diameter * 1e3:.2f}.stage2.X1_mm: the fit puts F1 at "
                f"{x1 * 1e3:.3g} mm, off the inserted needle [0, {depth_eval * 1e3:g}] mm "
                "(the two-point reduction does not represent these loads)")
        x1 = min(max(x1, 0.0), depth)  # on the needle
        f1 = _horner(self.stage2_F1, mm) * 1e-3
        f2 = _horner(self.stage2_F2, mm) * 1e-3
        return np.array([x1, depth]), ramp * np.array([f1, f2])


@dataclass(frozen=True)
class DistributedLoads:
    """The full transverse load q(s) of the FE (or wire) stage at solved depths, no fits.

    depths : (k,) m, strictly increasing solved depths L_j.
    s, ds : per depth, (m_j,) m — bin centres (arc length from the base) and widths;
        the bins tile [0, L_j].
    q : per depth, (m_j,) N/m — the distributed part of the load, +y (toward the magnet).
    tip : (k,) N — the point load at the tip s = L_j (e.g. the couple's m(L)).

    At a model depth l the load is interpolated in the normalised coordinate ξ = s/L:
    for L_j ≤ l ≤ L_{j+1}, w = (l − L_j)/(L_{j+1} − L_j), the forces of table j and of
    table j+1 act at x = ξ·l with weights (1 − w) and w (both tables' forces, each bin
    integrated with 2 Gauss points, and each tip load at x = l). So the resultant and the
    moment about the base divided by l interpolate linearly in depth, a tip pole stays at
    the tip, and a pull peak fixed in ξ moves with the depth. Below L_0 the first table's
    forces ramp linearly from zero at zero depth (as :class:`FitLoads` does); beyond the
    deepest depth there is no load to use (:meth:`check_covers` raises).
    """

    depths: tuple[float, ...]
    s: tuple[np.ndarray, ...]
    ds: tuple[np.ndarray, ...]
    q: tuple[np.ndarray, ...]
    tip: tuple[float, ...]

    def __post_init__(self):
        d = np.asarray(self.depths, float)
        k = d.size
        if k == 0 or np.any(d <= 0) or np.any(np.diff(d) <= 0):
            raise LoadsError("depths_mm: q(s) tables need positive, strictly increasing depths")
        if not (len(self.s) == len(self.ds) == len(self.q) == len(self.tip) == k):
            raise LoadsError("q(s) tables: need s, ds, q and a tip load for every depth")
        xi, f = [], []
        for j in range(k):
            s, ds, q = (np.asarray(a, float) for a in (self.s[j], self.ds[j], self.q[j]))
            if not (s.shape == ds.shape == q.shape and s.ndim == 1 and s.size):
                raise LoadsError(f"q(s) table at {d[j] * 1e3:g} mm: s, ds and q differ in shape")
            if not (np.all(np.isfinite(q)) and np.isfinite(self.tip[j])):
                raise LoadsError(f"q(s) table at {d[j] * 1e3:g} mm: q is not finite")
            if abs(np.sum(ds) - d[j]) > 1e-6 * d[j] or np.any(ds <= 0):
                raise LoadsError(
                    f"q(s) table at {d[j] * 1e3:g} mm: bins (ds_mm) must tile [0, depth]")
            x = (s[:, None] + 0.5 * ds[:, None] * _BIN_GX[None, :]).ravel()
            w = (0.5 * ds[:, None] * _BIN_GW[None, :] * q[:, None]).ravel()
            xi.append(np.append(x / d[j], 1.0))
            f.append(np.append(w, float(self.tip[j])))
        object.__setattr__(self, "_xi", tuple(xi))
        object.__setattr__(self, "_f", tuple(f))

    def check_covers(self, first: float, last: float) -> None:
        """Raise LoadsError if the insertion (depths first..last, m) goes beyond the tables."""
        hi = self.depths[-1]
        if last > hi + DEPTH_TOL or first < 0:
            raise LoadsError(
                f"depths_mm: the q(s) tables end at {hi * 1e3:g} mm and do not cover the "
                f"insertion {first * 1e3:g}..{last * 1e3:g} mm")

    def __call__(self, depth: float) -> tuple[np.ndarray, np.ndarray]:
        d = np.asarray(self.depths, float)
        if depth <= d[0]:
            return self._xi[0] * depth, self._f[0] * (depth / d[0])
        j = min(int(np.searchsorted(d, depth)) - 1, d.size - 2)
        w = (depth - d[j]) / (d[j + 1] - d[j])
        x = np.concatenate((self._xi[j], self._xi[j + 1])) * depth
        return x, np.concatenate(((1.0 - w) * self._f[j], w * self._f[j + 1]))


def _coef(entry: object, where: str) -> tuple[float, ...]:
    ok = (isinstance(entry, list) and len(entry) >= 1
          and all(isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c)
                  for c in entry))
    if not ok:
        raise LoadsError(f"{where}: must be a non-empty list of finite numbers")
    return tuple(float(c) for c in entry)


def _stage(block: dict, name: str, keys: Sequence[str], where: str):
    if name not in block:
        raise LoadsError(f"{where}.{name}: required key is missing")
    st = block[name]
    if st is None:
        return None
    if not isinstance(st, dict):
        raise LoadsError(f"{where}.{name}: must be an object or null")
    out = []
    for k in keys:
        if k not in st:
            raise LoadsError(f"{where}.{name}.{k}: required key is missing")
        out.append(_coef(st[k], f"{where}.{name}.{k}"))
    return out


def load_fits(path: str | Path, diameter: float) -> FitLoads:
    """Read and validate the fits of one ``diameter`` (m) from a fits.json file."""
    path = Path(path)
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        raise LoadsError(f"{path}: loads file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LoadsError(f"{path}: not valid JSON ({exc})") from None
    return fits_from_document(raw, diameter, str(path))


def fits_from_document(raw: object, diameter: float, path: str = "fits") -> FitLoads:
    """Validate the fits of one ``diameter`` (m) in a parsed fits document (the schema of
    fits.json); ``path`` names the source in error messages."""
    if not isinstance(raw, dict) or not isinstance(raw.get("diameters"), dict):
        raise LoadsError(f"{path}: diameters: required object is missing")
    # Keys are the diameter in mm, as short as exact (the pipeline's paths.diameter_key):
    # match by value, not by a format.
    key = f"{diameter * 1e3:.2f}"
    for k in raw["diameters"]:
        try:
            if abs(float(k) - diameter * 1e3) < 1e-6:
                key = k
                break
        except ValueError:
            continue
    if key not in raw["diameters"]:
        have = ", ".join(sorted(raw["diameters"])) or "none"
        raise LoadsError(f"{path}: diameters.{key}: no fits for this diameter (have: {have})")
    block = raw["diameters"][key]
    where = f"diameters.{key}"
    if not isinstance(block, dict):
        raise LoadsError(f"{path}: {where}: must be an object")
    rng = block.get("depth_range_mm")
    if not (isinstance(rng, list) and len(rng) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in rng)
            and math.isfinite(rng[0]) and math.isfinite(rng[1]) and 0 <= rng[0] < rng[1]):
        raise LoadsError(f"{path}: {where}.depth_range_mm: must be [lo, hi] with 0 <= lo < hi (mm)")
    if "switch_depth_mm" not in block:
        raise LoadsError(f"{path}: {where}.switch_depth_mm: required key is missing (null = never)")
    sw = block["switch_depth_mm"]
    if sw is not None and (isinstance(sw, bool) or not isinstance(sw, int | float)
                           or not math.isfinite(sw) or sw < 0):
        raise LoadsError(f"{path}: {where}.switch_depth_mm: must be a number >= 0 (mm) or null")
    try:
        s1 = _stage(block, "stage1", ("F_mN",), where)
        s2 = _stage(block, "stage2", ("F1_mN", "F2_mN", "X1_mm"), where)
    except LoadsError as exc:
        raise LoadsError(f"{path}: {exc}") from None
    starts_in_2 = sw is not None and sw <= rng[0]
    if s1 is None and not starts_in_2:
        raise LoadsError(f"{path}: {where}.stage1: null, but the needle starts in stage 1")
    if s2 is None and sw is not None and sw < rng[1]:
        raise LoadsError(f"{path}: {where}.stage2: null, but switch_depth_mm = {sw:g} < {rng[1]:g}")
    top1 = block.get("stage1_depth_max_mm")
    if top1 is not None and (isinstance(top1, bool) or not isinstance(top1, int | float)
                             or not math.isfinite(top1) or top1 < 0):
        raise LoadsError(f"{path}: {where}.stage1_depth_max_mm: must be a number >= 0 (mm)")
    return FitLoads(
        stage1_depth_max=None if top1 is None else top1 * 1e-3,
        diameter=diameter,
        depth_range=(rng[0] * 1e-3, rng[1] * 1e-3),
        switch_depth=None if sw is None else sw * 1e-3,
        stage1_F=None if s1 is None else s1[0],
        stage2_F1=None if s2 is None else s2[0],
        stage2_F2=None if s2 is None else s2[1],
        stage2_X1=None if s2 is None else s2[2],
        warnings=_warnings(block.get("warnings", []), f"{path}: {where}"),
    )


def _warnings(raw: object, where: str) -> tuple[str, ...]:
    if not (isinstance(raw, list) and all(isinstance(w, str) for w in raw)):
        raise LoadsError(f"{where}.warnings: must be a list of strings")
    return tuple(raw)
