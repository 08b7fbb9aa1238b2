"""The gel's Young's modulus E_T from its own indentation record, with an uncertainty.

SI units for all inputs and outputs (a CSV file is read in its own ``depth_mm, force_N``
columns and converted once).

:func:`modulus_from_record` checks that the record is an indentation curve, runs
:func:`tissue.indentation.oliver_pharr` on it and attaches an uncertainty from a
**residual bootstrap** of the two fits E depends on:

* the Hertzian onset fit ``P = b + c·max(h − h0, 0)^{3/2}`` that places the contact
  point (on the loading points up to ``onset_fraction`` of the peak), and
* the degree-4 unloading polynomial that gives P_max and the contact stiffness S.

Each replicate replaces the forces in those two windows by the fitted curves plus
residuals drawn with replacement from the pooled residuals of both fits, and reruns the
whole chain (contact point included).  The standard deviation and the 2.5–97.5 %
percentiles of the replicates' E are reported.  The bootstrap measures the noise's
effect only: the method's own bias (ε = 0.75 is exact for a paraboloid; on an exact
sphere to h/R = 0.8 it reads E 0.8 % low, docs/tissue.md) and the assumed ν are not in it.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tissue.indentation import DEPTH, FORCE, clean_indentation, oliver_pharr

__all__ = ["ModulusResult", "modulus_from_record", "modulus_of_record", "read_indentation_csv"]

MM = 1e-3
#: An indentation shallower than this (m) is taken for a record written in metres.
MIN_DEPTH_SPAN = 0.05e-3
#: ... and one deeper than this (m) for a record written in mm but passed as SI.
MAX_DEPTH_SPAN = 0.05
#: Fewest points a record must have (load and unload together).
MIN_POINTS = 40
#: A force below −NEGATIVE_FRACTION·P_max (after the load-cell zero) is refused.
NEGATIVE_FRACTION = 0.1


@dataclass(frozen=True)
class ModulusResult:
    """E_T of a gel from its indentation record, SI units.

    E : Pa — Oliver–Pharr on the record itself.
    E_std : Pa — standard deviation of E over the bootstrap replicates.
    E_ci : (Pa, Pa) — 2.5 and 97.5 % percentiles of the replicates.
    fit_window : (m, m) — stage displacements spanned by the unloading fit.
    fit_load_window : (N, N) — loads spanned by the unloading fit (lowest, P_max).
    noise : N — standard deviation of the pooled fit residuals.
    n_boot : replicates used (all of them converged).
    poisson : ν assumed for the gel.
    """

    E: float
    E_std: float
    E_ci: tuple[float, float]
    fit_window: tuple[float, float]
    fit_load_window: tuple[float, float]
    noise: float
    n_boot: int
    poisson: float
    contact_offset: float  #: m
    stiffness: float  #: S, N/m
    P_max: float  #: N


def read_indentation_csv(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """``(depth m, force N)`` from a CSV with the header ``depth_mm, force_N``."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = [h.strip() for h in next(reader, [])]
        for name in (DEPTH, FORCE):
            if name not in header:
                hint = ""
                if name == DEPTH and any(h.startswith("depth") for h in header):
                    hint = f"; convert the depth column to mm and name it {DEPTH}"
                if name == FORCE and any(h.startswith("force") for h in header):
                    hint = f"; convert the force column to N and name it {FORCE}"
                raise ValueError(f"{name}: column missing from {path} (has "
                                 f"{', '.join(header) or 'no header'}){hint}")
        i, j = header.index(DEPTH), header.index(FORCE)
        depth, force = [], []
        for row_no, row in enumerate(reader):
            if not any(c.strip() for c in row):  # a blank line (e.g. at the end)
                continue
            try:
                depth.append(float(row[i]) if row[i].strip() else math.nan)
                force.append(float(row[j]) if row[j].strip() else math.nan)
            except (ValueError, IndexError):
                raise ValueError(f"{DEPTH}/{FORCE}: row {row_no} of {path} is not two "
                                 "numbers") from None
    return np.asarray(depth) * MM, np.asarray(force)


def _as_record(record) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(depth m, force N, from_file)`` from a path, a (depth, force) pair or an (n, 2) array."""
    if isinstance(record, str | os.PathLike):
        return (*read_indentation_csv(record), True)
    arr = np.asarray(record, dtype=float) if not isinstance(record, tuple) else None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == 2:
        return arr[:, 0], arr[:, 1], False
    if isinstance(record, tuple | list) and len(record) == 2:
        return np.asarray(record[0], float), np.asarray(record[1], float), False
    raise ValueError("record: must be a CSV path, a (depth, force) pair or an (n, 2) array")


def _check_curve(h, P, from_file: bool) -> None:
    """Refuse, in one line, what is not a spherical indentation load–unload curve."""
    if h.size < MIN_POINTS:
        raise ValueError(f"{DEPTH}: only {h.size} points; an indentation record needs at "
                         f"least {MIN_POINTS}")
    span = float(np.nanmax(h) - np.nanmin(h))
    if from_file and span < MIN_DEPTH_SPAN:
        raise ValueError(f"{DEPTH}: the depth spans only {span / MM:.3g} mm; is the column in "
                         "metres? It must be in mm")
    if not from_file and span > MAX_DEPTH_SPAN:
        raise ValueError(f"{DEPTH}: the depth spans {span:.3g} m; arrays are SI (m): was it "
                         "given in mm?")
    deepest, shallowest = int(np.nanargmax(h)), int(np.nanargmin(h))
    if not P[deepest] > P[shallowest]:
        raise ValueError(f"{FORCE}: the force at the deepest point is not above the force at "
                         "the shallowest; the load must be positive in compression")


def _onset_model(h, P, b, h0, i_max, onset_fraction):
    """Indices of the onset-fit window and the fitted Hertzian values there."""
    Pl = P[: i_max + 1] - b
    above = np.flatnonzero(Pl > onset_fraction * Pl.max())
    idx = np.arange(above[0])
    s = np.clip(h[idx] - h0, 0.0, None) ** 1.5
    c = float(np.dot(Pl[idx], s) / np.dot(s, s)) if np.any(s > 0) else 0.0
    return idx, b + c * s


def _checked_fit(record, op: dict):
    """Oliver–Pharr on a record that passed every check: ``(result, h, P, i_max)``."""
    op = dict(op)
    depth, force, from_file = _as_record(record)
    _check_curve(depth, force, from_file)
    drop_nan = op.pop("drop_nan", False)
    h, P, _rows, i_max = clean_indentation(depth, force, drop_nan=drop_nan)
    res = oliver_pharr(h, P, **op)
    low = float(np.min(P - res.baseline))
    if low < -NEGATIVE_FRACTION * res.P_max:
        raise ValueError(f"{FORCE}: forces reach {low:.3g} N below the load-cell zero "
                         f"({NEGATIVE_FRACTION:.0%} of P_max = {res.P_max:.3g} N); the load "
                         "must be positive in compression")
    return res, h, P, i_max


def modulus_of_record(record, *, poisson: float, indenter_diameter: float = 10e-3,
                      **op_options):
    """E_T (Pa) of a gel from its indentation record, without the bootstrap: the
    :class:`tissue.indentation.IndentationResult` of :func:`tissue.indentation.oliver_pharr`
    (default fit window: the unloading points down to 20 % of the peak) on a record that
    passed the same checks as :func:`modulus_from_record` (a one-line ValueError naming the
    column otherwise).  What a config's ``youngs_modulus_record`` is read with."""
    op = {"poisson": poisson, "indenter_diameter": indenter_diameter, **op_options}
    return _checked_fit(record, op)[0]


def modulus_from_record(
    record,
    *,
    poisson: float = 0.5,
    indenter_diameter: float = 10e-3,
    n_boot: int = 200,
    seed: int = 0,
    **op_options,
) -> ModulusResult:
    """E_T (Pa) of a gel with its bootstrap uncertainty, from a spherical indentation record.

    Parameters
    ----------
    record : path (CSV, ``depth_mm, force_N``), ``(depth m, force N)`` pair, or (n, 2) array
        Loading then unloading.  Arrays are SI.
    poisson : float
        ν of the gel (0.5 by default: nearly incompressible; E ∝ 1 − ν²).
    indenter_diameter : float, m
        Sphere diameter.
    n_boot : int
        Bootstrap replicates (≥ 20).
    seed : int
        Seed of the bootstrap's random draws.
    op_options
        Passed to :func:`tissue.indentation.oliver_pharr` (``unload_fraction``,
        ``onset_fraction``, ``contact``, ``baseline``, ``drop_nan``, ...).

    Raises a one-line ValueError for a record that is not an indentation curve: too few
    points, a non-monotone branch or no unloading (from
    :func:`tissue.indentation.clean_indentation`), a depth span that betrays the wrong
    unit, no positive force, or forces well below the load-cell zero.
    """
    if isinstance(n_boot, bool) or not isinstance(n_boot, int) or n_boot < 20:
        raise ValueError(f"n_boot = {n_boot!r}: must be an integer >= 20")
    op = {"poisson": poisson, "indenter_diameter": indenter_diameter, **op_options}
    res, h, P, i_max = _checked_fit(record, op)
    op.pop("drop_nan", None)  # h and P are clean now

    onset_fraction = op.get("onset_fraction", 0.1)
    fitted = P.copy()
    if "contact" in op and op["contact"] is not None:
        on_idx = np.arange(0)
    else:
        on_idx, on_fit = _onset_model(h, P, res.baseline, res.contact_offset, i_max,
                                      onset_fraction)
        fitted[on_idx] = on_fit
    un_idx = np.arange(res.i_max, res.i_fit_end + 1)
    poly = np.polynomial.Polynomial(res.unload_poly)
    fitted[un_idx] = poly(h[un_idx]) + res.baseline
    window = np.concatenate([on_idx, un_idx])
    resid = P[window] - fitted[window]
    # residuals of a least-squares fit are smaller than the noise: inflate by the dof lost
    n_par = (3 if on_idx.size else 0) + len(res.unload_poly)
    resid = resid * math.sqrt(window.size / max(window.size - n_par, 1))
    rng = np.random.default_rng(seed)
    boot = np.empty(n_boot)
    for k in range(n_boot):
        Pk = P.copy()
        Pk[window] = fitted[window] + rng.choice(resid, size=window.size, replace=True)
        boot[k] = oliver_pharr(h, Pk, **op).E
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return ModulusResult(
        E=res.E,
        E_std=float(np.std(boot, ddof=1)),
        E_ci=(float(lo), float(hi)),
        fit_window=res.fit_depth_range,
        fit_load_window=(float(poly(res.fit_depth_range[0])), res.P_max),
        noise=float(np.std(resid)),
        n_boot=n_boot,
        poisson=float(poisson),
        contact_offset=res.contact_offset,
        stiffness=res.stiffness,
        P_max=res.P_max,
    )
