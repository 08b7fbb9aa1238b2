"""The ``samples`` docs block: what a study's ``samples.csv`` says per needle, and its cost.

A study's tables (``morris.csv``, ``active_bands.csv``) give its measures; the docs' prose
also wants the plain counts behind them: how many samples end on each side of the needle
and where they lie, how the coupled model's samples end (converged, snapped, refused, not
converged), which share ends on the magnet's side within a range of one input, and what
the run cost. :func:`summarise` reads them from ``samples.csv`` and ``timing.json``, with
the percentiles of :func:`pipeline.studies.analysis.percentiles` (the bands' own), so the
prose quotes a block that ``make docs`` writes instead of numbers typed by hand.

A block may name conditions on the inputs after its folder, each ``input<value``,
``input<=value``, ``input>=value`` or ``input>value``::

    <!-- generated: samples results/studies/bands nu_T<0.46 nu_T>=0.48 -->

and then shows, for all samples and within each condition, the share on the magnet's side
(a tip deflection below zero, or snapped) among the samples with an outcome.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from pipeline.report.cells import number, read_csv, read_json

__all__ = ["parse_condition", "summarise"]

_TIP = re.compile(r"^tip_d(?P<d>[\d.]+)_mm$")
_COND = re.compile(r"^(?P<input>\w+)(?P<op><=|>=|<|>)(?P<value>[+-]?\d+(?:\.\d*)?(?:e[+-]?\d+)?)$")
_OPS = {"<": lambda x, v: x < v, "<=": lambda x, v: x <= v, ">": lambda x, v: x > v,
        ">=": lambda x, v: x >= v}


def parse_condition(text: str) -> tuple[str, str, float]:
    """(input, operator, value) of a block's condition such as ``nu_T<0.46``; a one-line
    ValueError naming the condition when it is malformed."""
    m = _COND.match(text)
    if m is None:
        raise ValueError(f"samples block condition {text!r}: must be <input><op><number> "
                         "with op one of <, <=, >=, > (e.g. nu_T<0.46)")
    return m["input"], m["op"], float(m["value"])


def _median(xs: list[float]) -> float | None:
    import numpy as np

    from pipeline.studies.analysis import percentiles

    return float(percentiles(np.array(xs, float), (50.0,))[0]) if xs else None


def _needle(rows: list[dict[str, str]], tag: str) -> dict[str, Any]:
    """Counts and tip statistics (mm) of one needle's column ``tip_d<tag>_mm``."""
    import numpy as np

    from pipeline.studies.analysis import percentiles

    outcome = f"outcome_d{tag}"
    status = [r.get(outcome) for r in rows]
    tip = [number(r[f"tip_d{tag}_mm"]) for r in rows]
    has = [t for t, s in zip(tip, status, strict=True)
           if t is not None and math.isfinite(t) and s in (None, "converged")]
    p05, p50, p95 = (percentiles(np.array(has, float)) if has else [None] * 3)
    count = (lambda s: sum(1 for x in status if x == s)) if outcome in rows[0] else None
    warn = f"fit_warnings_d{tag}"
    return {
        "diameter": tag, "samples": len(rows), "with_tip": len(has),
        "p05": p05, "p50": p50, "p95": p95,
        "min": min(has) if has else None, "max": max(has) if has else None,
        "bevel": sum(1 for t in has if t > 0), "bevel_median": _median([t for t in has if t > 0]),
        "magnet": sum(1 for t in has if t < 0),
        "magnet_median": _median([t for t in has if t < 0]),
        "snapped": count and count("snapped"), "refused": count and count("refused"),
        "not_converged": count and count("not_converged"),
        "fit_warnings": (sum(1 for r in rows if (number(r[warn]) or 0) > 0)
                         if warn in rows[0] else None),
    }


def _side(rows: list[dict[str, str]], tag: str) -> tuple[int, int]:
    """(on the magnet's side, with an outcome) of one needle over ``rows``."""
    on, known = 0, 0
    for r in rows:
        status = r.get(f"outcome_d{tag}")
        if status == "snapped":
            on, known = on + 1, known + 1
        elif status in (None, "converged"):
            t = number(r[f"tip_d{tag}_mm"])
            if t is not None:
                on, known = on + (t < 0), known + 1
    return on, known


def summarise(folder: Path, *conditions: str) -> dict[str, Any] | None:
    """The block's data: per needle the counts and tips of ``samples.csv``, the share on the
    magnet's side for all samples and within each of ``conditions``, and ``timing.json``.
    None (the block is skipped, as for a folder with no run) when a condition names an
    input the run did not vary: another study written under the same name."""
    folder = Path(folder)
    parsed = [parse_condition(text) for text in conditions]
    rows = read_csv(folder / "samples.csv")
    if not rows:
        raise ValueError(f"{folder / 'samples.csv'}: no samples")
    tags = [m["d"] for c in rows[0] if (m := _TIP.match(c))]
    study = read_json(folder / "study.json") or {}
    inputs = [i["name"] for i in study.get("inputs", [])]
    if any(name not in inputs for name, _, _ in parsed):
        return None
    groups = [("all", rows)]
    for name, op, value in parsed:
        groups.append((f"`{name}` {op.replace('<=', '≤').replace('>=', '≥')} {value:g}",
                       [r for r in rows if _OPS[op](float(r[name]), value)]))
    return {
        "coupled": f"outcome_d{tags[0]}" in rows[0] if tags else False,
        "needles": [_needle(rows, t) for t in tags],
        "diameters": tags,
        "sides": [{"label": label, "n": len(rs), "cells": [_side(rs, t) for t in tags]}
                  for label, rs in groups],
        "timing": read_json(folder / "timing.json"),
        "summary": study,
    }
