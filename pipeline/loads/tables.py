"""The point-load tables ``results/loads/d*.csv``: their columns, their rows from the
reduction (:class:`pipeline.loads.reduce.StageLoads`) and their checked reading."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.config import paths
from pipeline.config.io import read_columns
from pipeline.loads.reduce import StageLoads

__all__ = ["LOADS_COLUMNS", "loads_columns", "loads_rows", "read_loads_table"]

LOADS_COLUMNS = (
    "depth_mm",
    "stage",
    "F_mN",
    "F1_mN",
    "F2_mN",
    "X1_mm",
    "M_base_mN_mm",
    "pull_peaks",
)

def _mN(v: float | None) -> float | None:
    return None if v is None else v * 1e3


def loads_rows(loads: Sequence[StageLoads]) -> list[list[Any]]:
    """Rows of ``results/loads/d*.csv`` (units in :data:`LOADS_COLUMNS`)."""
    return [
        [
            pl.depth * 1e3,
            pl.stage,
            _mN(pl.F),
            _mN(pl.F1),
            _mN(pl.F2),
            _mN(pl.X1),
            pl.moment * 1e6,
            pl.pull_peaks,
        ]
        for pl in loads
    ]


def loads_columns(loads: Sequence[StageLoads]) -> dict[str, np.ndarray]:
    """The columns of a loads table (as :func:`read_loads_table` returns them) from point
    loads in memory: empty cells are NaN. For studies and the coupled loop, which fit
    without writing ``results/loads/d*.csv``."""
    rows = loads_rows(loads)
    return {
        name: np.array([np.nan if r[i] is None else r[i] for r in rows], float)
        for i, name in enumerate(LOADS_COLUMNS)
    }


def read_loads_table(path: str | Path, depths: Sequence[float]) -> dict[str, np.ndarray]:
    """Columns of a loads table (``results/loads/d*.csv``), checked against the sweep.

    ``depths`` (m) are the config's sweep depths: the table must hold exactly one row per
    depth, in order (a truncated, cut or duplicated table is a one-line ValueError), with
    a stage of 1 or 2 and that stage's loads in every row.
    """
    cols = read_columns(path, LOADS_COLUMNS, allow_nan=True)
    for key in ("depth_mm", "stage", "M_base_mN_mm", "pull_peaks"):
        bad = np.flatnonzero(~np.isfinite(cols[key]))
        if bad.size:
            raise ValueError(f"{key}: empty or non-finite cell at row {bad[0]} of {path}")
    want = np.asarray(depths, float) * 1e3
    got = cols["depth_mm"]
    if got.shape != want.shape or not np.allclose(got, want, rtol=0, atol=paths.TAG_RESOLUTION_MM):
        raise ValueError(
            f"depth_mm: {path} has depths {_span(got)}, the sweep has {_span(want)} "
            "(a truncated or damaged table: delete it and rerun make)"
        )
    stage = cols["stage"]
    if not np.all(np.isin(stage, (1, 2))):
        row = int(np.flatnonzero(~np.isin(stage, (1, 2)))[0])
        raise ValueError(f"stage: {stage[row]:g} at row {row} of {path}: must be 1 or 2")
    for st, keys in ((1, ("F_mN",)), (2, ("F1_mN", "F2_mN", "X1_mm"))):
        for key in keys:
            bad = np.flatnonzero((stage == st) & ~np.isfinite(cols[key]))
            if bad.size:
                raise ValueError(
                    f"{key}: empty or non-finite cell at row {bad[0]} (stage {st}) of {path}"
                )
    return cols


def _span(depth_mm: np.ndarray) -> str:
    if depth_mm.size == 0:
        return "none"
    return f"{depth_mm.size} rows, {depth_mm[0]:g}..{depth_mm[-1]:g} mm"
