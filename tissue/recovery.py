"""How well both characterisation chains recover known E and G_c from synthetic records.

:func:`recovery_table` runs Oliver–Pharr and the rupture-toughness chain on records made
from a :class:`tissue.PhantomSpec` (with and without force noise, over seeds), and the
bias of E against indentation depth without noise. SI units inside; the rows' depths are
in mm and the errors are relative (recovered / true − 1).
"""

from __future__ import annotations

import numpy as np

from tissue.indentation import oliver_pharr
from tissue.synthetic import PhantomSpec, indentation_record, insertion_record
from tissue.toughness import rupture_toughness

__all__ = ["RECOVERY_COLUMNS", "recovery_table"]

RECOVERY_COLUMNS = (
    "quantity",
    "noise",
    "depth_mm",
    "n_seeds",
    "mean_error",
    "std_error",
    "max_abs_error",
)
#: Indentation depths of the bias study, as fractions of the sphere's radius.
DEPTH_FRACTIONS = (0.1, 0.2, 0.4, 0.8)


def e_error(spec: PhantomSpec, noise: float, seed: int, depth: float, hysteresis: float) -> float:
    """Relative error of Oliver–Pharr's E on one synthetic record (noise N, depth m)."""
    r = indentation_record(
        spec.modulus,
        spec.poisson,
        indenter_diameter=spec.indenter_diameter,
        depth_max=depth,
        spacing=depth / 400,
        noise=noise,
        hysteresis=hysteresis,
        seed=seed,
    )
    res = oliver_pharr(
        r.depth, r.force, poisson=spec.poisson, indenter_diameter=spec.indenter_diameter
    )
    return res.E / spec.modulus - 1.0


def gc_error(spec: PhantomSpec, noise: float, seed: int) -> float:
    """Relative error of G_c (Eqs. 15–17) on one synthetic insertion record (noise N)."""
    r = insertion_record(
        spec.toughness,
        spec.needle_diameter,
        spec.sample_length,
        spec.friction_per_length,
        noise=noise,
        seed=seed,
    )
    res = rupture_toughness(
        r.displacement,
        r.force,
        sample_length=spec.sample_length,
        needle_diameter=spec.needle_diameter,
    )
    return res.gc / spec.toughness - 1.0


def recovery_table(spec: PhantomSpec, seeds: int) -> list[list]:
    """Rows of :data:`RECOVERY_COLUMNS`: E and G_c without noise, with the spec's noise over
    ``seeds`` seeds (≥ 1), and E without noise at :data:`DEPTH_FRACTIONS` of the radius."""
    if not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds = {seeds!r}: must be an integer >= 1")
    depth, hyst = spec.indentation_depth, spec.hysteresis
    n_e, n_g = spec.indentation_noise, spec.insertion_noise
    cases = [
        ("E", "none", [e_error(spec, 0.0, 0, depth, hyst)]),
        ("E", f"{n_e * 1e3:g} mN", [e_error(spec, n_e, s, depth, hyst) for s in range(seeds)]),
        ("G_c", "none", [gc_error(spec, 0.0, 0)]),
        ("G_c", f"{n_g * 1e3:g} mN", [gc_error(spec, n_g, s) for s in range(seeds)]),
    ]
    rows = []
    for quantity, label, errs in cases:
        e = np.asarray(errs)
        at = depth * 1e3 if quantity == "E" else None
        rows.append([quantity, label, at, e.size, e.mean(), e.std(), np.abs(e).max()])
    for frac in DEPTH_FRACTIONS:
        d = frac * spec.indenter_diameter / 2
        e = e_error(spec, 0.0, 0, d, 0.0)
        rows.append(["E", "none", d * 1e3, 1, e, 0.0, abs(e)])
    return rows
