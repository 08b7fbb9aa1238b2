"""The studies' analyses: Morris measures, the percentile bands of the active prediction,
their convergence in the sample count, and which input to measure next.

Each function takes the sample matrix and the evaluations in sample order (as
:func:`pipeline.study.evaluate_all` returns them) and returns the rows of its table;
``targets`` are the model's (diameter mm, output name, measured active deflection mm).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.study_file import Study

__all__ = [
    "BAND",
    "BANDS_COLUMNS",
    "CONVERGENCE_COLUMNS",
    "MEASURE_COLUMNS",
    "MORRIS_COLUMNS",
    "analyse_bands",
    "analyse_convergence",
    "analyse_measure_next",
    "analyse_morris",
    "band",
    "conditional_band_width",
    "convergence_counts",
]

#: percentiles of the band (%)
BAND = (5.0, 50.0, 95.0)


def _outputs_matrix(results: list[dict[str, float]], name: str) -> np.ndarray:
    return np.array([r[name] for r in results], float)


def analyse_morris(study: Study, X: np.ndarray, results: list[dict[str, float]],
                   targets: list[tuple[float, str, float | None]]) -> list[list[Any]]:
    """Rows of morris.csv: input, diameter_mm, mu_star_mm, sigma_mm, mu_mm, mu_star_conf_mm.

    Elementary effects per unit of the normalised range (SALib's convention): for an input
    acting linearly, μ* is the change of the tip deflection across the input's whole range.
    """
    from SALib.analyze import morris

    rows = []
    for d_mm, name, _ in targets:
        Y = _outputs_matrix(results, name)
        Si = morris.analyze(study.problem(), X, Y, num_levels=study.settings["levels"],
                            seed=study.settings["seed"])
        for k, inp in enumerate(study.names):
            rows.append([inp, d_mm, float(Si["mu_star"][k]), float(Si["sigma"][k]),
                         float(Si["mu"][k]), float(Si["mu_star_conf"][k])])
    return rows


MORRIS_COLUMNS = ("input", "diameter_mm", "mu_star_mm", "sigma_mm", "mu_mm", "mu_star_conf_mm")
BANDS_COLUMNS = ("diameter_mm", "p05_mm", "p50_mm", "p95_mm", "prob_magnet_side",
                 "active_exp_mm", "exp_inside_band")
CONVERGENCE_COLUMNS = ("diameter_mm", "n_samples", "p05_mm", "p50_mm", "p95_mm",
                       "band_width_mm", "prob_magnet_side")
MEASURE_COLUMNS = ("input", "diameter_mm", "S1", "S1_conf", "band_width_mm",
                   "band_width_if_known_mm", "band_reduction_pct")


def band(y: np.ndarray) -> tuple[float, float, float, float]:
    """(p05, p50, p95, fraction < 0) of tip deflections y (+ bevel side, − magnet side)."""
    p = np.percentile(y, BAND)
    return float(p[0]), float(p[1]), float(p[2]), float(np.mean(y < 0))


def analyse_bands(targets, results) -> list[list[Any]]:
    rows = []
    for d_mm, name, exp in targets:
        p05, p50, p95, magnet = band(_outputs_matrix(results, name))
        inside = None if exp is None else ("true" if p05 <= exp <= p95 else "false")
        rows.append([d_mm, p05, p50, p95, magnet, exp, inside])
    return rows


def convergence_counts(n: int) -> list[int]:
    """Sample counts at which the band is recomputed: 50, 100, 200, ... and n."""
    counts = [c for c in (25, 50, 100, 200, 300, 400, 500, 750, 1000, 1500, 2000) if c < n]
    return [*counts, n]


def analyse_convergence(targets, results) -> list[list[Any]]:
    """The band from the first n samples, for growing n."""
    rows = []
    for d_mm, name, _ in targets:
        y = _outputs_matrix(results, name)
        for n in convergence_counts(len(y)):
            p05, p50, p95, magnet = band(y[:n])
            rows.append([d_mm, n, p05, p50, p95, p95 - p05, magnet])
    return rows


def conditional_band_width(x: np.ndarray, y: np.ndarray, bins: int = 10) -> float:
    """Mean 5–95 % band width of y within equal-count bins of x: the band left if x were known."""
    order = np.argsort(x, kind="stable")
    widths = []
    for part in np.array_split(order, bins):
        p = np.percentile(y[part], (BAND[0], BAND[2]))
        widths.append(p[1] - p[0])
    return float(np.mean(widths))


def analyse_measure_next(study: Study, X: np.ndarray, targets, results) -> list[list[Any]]:
    """Which input, known exactly, narrows the band most: first-order indices (SALib RBD-FAST
    on the given sample: the expected fraction of variance removed by knowing the input) and
    the band width left within equal-count bins of the input."""
    from SALib.analyze import rbd_fast

    rows = []
    for d_mm, name, _ in targets:
        y = _outputs_matrix(results, name)
        if np.ptp(y) == 0:
            continue
        Si = rbd_fast.analyze(study.problem(), X, y, seed=study.settings["seed"])
        p05, _, p95, _ = band(y)
        for k, inp in enumerate(study.names):
            w = conditional_band_width(X[:, k], y)
            rows.append([inp, d_mm, float(Si["S1"][k]), float(Si["S1_conf"][k]), p95 - p05, w,
                         100 * (1 - w / (p95 - p05)) if p95 > p05 else 0.0])
    return rows
