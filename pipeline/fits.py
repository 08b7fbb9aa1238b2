"""Polynomial fits of the point loads in insertion depth: the FE → needle-model interface.

``results/loads/fits.json`` holds, per diameter, ascending coefficients ``c`` such
that ``numpy.polynomial.Polynomial(c)(depth_mm)`` gives the load in mN (``F_mN``,
``F1_mN``, ``F2_mN``) or the position in mm (``X1_mm``). Stage 1 applies for
depths below ``switch_depth_mm``, stage 2 at and beyond it.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial

from pipeline.reduce import PointLoads

__all__ = [
    "CONVENTION",
    "LOADS_COLUMNS",
    "LoadFitOptions",
    "fit_diameter",
    "fit_polynomial",
    "read_fits",
    "read_loads_csv",
    "loads_rows",
]

CONVENTION = (
    "numpy.polynomial.Polynomial(coef)(depth_mm), coef ascending; "
    "F*_mN in mN, X1_mm in mm (from the needle base)"
)
SIGN = "positive toward the magnet (+y)"
LOADS_COLUMNS = ("depth_mm", "stage", "F_mN", "F1_mN", "F2_mN", "X1_mm", "M_base_mN_mm")


@dataclasses.dataclass(frozen=True)
class LoadFitOptions:
    """How point loads are found and fitted (config section ``[loads]``)."""

    force_degree: int = dataclasses.field(default=3, metadata={"ge": 0, "le": 5})
    position_degree: int = dataclasses.field(default=1, metadata={"ge": 0, "le": 3})
    #: A repulsive tip region must carry this fraction of the absolute base moment.
    stage_moment_tol: float = dataclasses.field(default=0.05, metadata={"gt": 0.0, "lt": 1.0})
    #: Cells this close to the tip form the tip region (the end pole); the pull peak is not
    #: searched this close to the base.
    end_zone: float = dataclasses.field(default=2e-3, metadata={"unit": "mm", "gt": 0.0})
    #: Add the exact point F(0) = 0 (a needle of zero length carries no load) to the stage-1 fit.
    anchor_origin: bool = True
    #: What the needle model takes: the paper's fitted point loads, or the full q(s) of every
    #: solved depth interpolated in depth (``needle.DistributedLoads``; no fits involved).
    mode: str = dataclasses.field(
        default="point_loads", metadata={"choices": ("point_loads", "distributed")}
    )


def fit_polynomial(
    x: Sequence[float], y: Sequence[float], degree: int
) -> tuple[list[float], float, int]:
    """Least-squares polynomial in ``x``; returns ascending coefficients, RMS residual, degree used.

    The degree drops to ``len(x) - 1`` when there are too few points for it.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.size == 0:
        raise ValueError("fit: no points to fit")
    deg = min(degree, x.size - 1)
    poly = Polynomial.fit(x, y, deg).convert()
    coef = np.zeros(deg + 1)
    coef[: poly.coef.size] = poly.coef
    rms = float(np.sqrt(np.mean((Polynomial(coef)(x) - y) ** 2)))
    return [float(c) for c in coef], rms, deg


def _mN(v: float | None) -> float | None:
    return None if v is None else v * 1e3


def loads_rows(loads: Sequence[PointLoads]) -> list[list[Any]]:
    """Rows of ``results/loads/d*.csv`` (units in :data:`LOADS_COLUMNS`)."""
    return [
        [pl.depth * 1e3, pl.stage, _mN(pl.F), _mN(pl.F1), _mN(pl.F2), _mN(pl.X1), pl.moment * 1e6]
        for pl in loads
    ]


def read_loads_csv(path: str | Path) -> list[dict[str, float | None]]:
    """Rows of a loads CSV as dicts keyed by column name (blank cells → None)."""
    with Path(path).open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or set(LOADS_COLUMNS) - set(rows[0]):
        raise ValueError(f"{path}: not a loads table (columns {', '.join(LOADS_COLUMNS)})")
    return [{k: (float(v) if v != "" else None) for k, v in r.items()} for r in rows]


def fit_diameter(rows: Sequence[dict], diameter_mm: float, opts: LoadFitOptions) -> dict[str, Any]:
    """The fits.json entry of one diameter from its loads table rows."""
    depth = np.array([r["depth_mm"] for r in rows])
    stage = np.array([int(r["stage"]) for r in rows])
    s1, s2 = stage == 1, stage == 2
    if np.any(np.diff(stage) < 0):
        raise ValueError(f"d{diameter_mm:.2f}: stage goes back from 2 to 1; expected one switch")
    entry: dict[str, Any] = {
        "diameter_mm": diameter_mm,
        "depth_range_mm": [
            0.0 if opts.anchor_origin and s1.any() else float(depth[0]),
            float(depth[-1]),
        ],
        "switch_depth_mm": float(depth[s2][0]) if s2.any() else None,
        "stage1": None,
        "stage2": None,
        "degree": {},
        "residual_rms": {},
    }
    if s1.any():
        x, y = depth[s1], np.array([r["F_mN"] for r, k in zip(rows, s1, strict=True) if k])
        if opts.anchor_origin:
            x, y = np.concatenate([[0.0], x]), np.concatenate([[0.0], y])
        coef, rms, deg = fit_polynomial(x, y, opts.force_degree)
        entry["stage1"] = {"F_mN": coef}
        entry["degree"]["F_mN"], entry["residual_rms"]["F_mN"] = deg, rms
    if s2.any():
        entry["stage2"] = {}
        for key, degree in (
            ("F1_mN", opts.force_degree),
            ("F2_mN", opts.force_degree),
            ("X1_mm", opts.position_degree),
        ):
            y = [r[key] for r, k in zip(rows, s2, strict=True) if k]
            coef, rms, deg = fit_polynomial(depth[s2], y, degree)
            entry["stage2"][key] = coef
            entry["degree"][key], entry["residual_rms"][key] = deg, rms
    return entry


def fits_document(entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The whole fits.json document."""
    return {
        "convention": CONVENTION,
        "sign": SIGN,
        "diameters": {f"{e['diameter_mm']:.2f}": e for e in entries},
    }


def read_fits(path: str | Path) -> dict[str, Any]:
    """Read and check fits.json (the schema written by :func:`fits_document`)."""
    doc = json.loads(Path(path).read_text())
    if doc.get("convention") != CONVENTION or not isinstance(doc.get("diameters"), dict):
        raise ValueError(f"{path}: not a fits file of this schema")
    return doc


def evaluate(entry: dict[str, Any], depth_mm: np.ndarray) -> dict[str, np.ndarray]:
    """Fitted loads of one diameter at ``depth_mm``; NaN where a stage does not apply."""
    depth_mm = np.asarray(depth_mm, float)
    switch = entry["switch_depth_mm"]
    in2 = depth_mm >= switch if switch is not None else np.zeros(depth_mm.shape, bool)
    out = {}
    for stage, mask in (("stage1", ~in2), ("stage2", in2)):
        for key, coef in (entry[stage] or {}).items():
            out[key] = np.where(mask, Polynomial(coef)(depth_mm), math.nan)
    return out
