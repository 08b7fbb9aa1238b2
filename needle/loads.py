"""Actuation loads for the insertion model: FE fits (Eqs. 18–19) or fixed point loads.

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
from numpy.polynomial import Polynomial

__all__ = ["FitLoads", "LoadsError", "PointLoads", "fits_from_document", "load_fits"]

#: Depths may exceed the fitted range by this much (m): round-off of mm ↔ m conversions.
DEPTH_TOL = 1e-6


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
            return np.array([depth]), ramp * np.array([Polynomial(self.stage1_F)(mm) * 1e-3])
        x1 = float(np.clip(Polynomial(self.stage2_X1)(mm) * 1e-3, 0.0, depth))
        f1 = Polynomial(self.stage2_F1)(mm) * 1e-3
        f2 = Polynomial(self.stage2_F2)(mm) * 1e-3
        return np.array([x1, depth]), ramp * np.array([f1, f2])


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
    return fits_from_document(raw, diameter, path)


def fits_from_document(raw: object, diameter: float, path: str | Path = "fits") -> FitLoads:
    """Validate the fits of one ``diameter`` (m) from a parsed fits.json document (a dict);
    ``path`` names it in errors. :func:`load_fits` reads the file and calls this."""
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
    )
