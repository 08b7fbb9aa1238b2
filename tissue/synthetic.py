"""Synthetic test records with known answers (seeded, SI units).

* :func:`indentation_record`: a rigid sphere pressed into an elastic half-space
  and withdrawn, by Sneddon's exact solution for a spherical profile (default) or
  Hertz's paraboloid approximation, with a stage travel in air before contact,
  an optional loading-branch hysteresis, a load-cell zero and Gaussian noise.
* :func:`insertion_record`: a needle driven through a sample of length L1 at
  constant speed: a constant cutting force ``G_c·w`` while the tip is inside,
  friction proportional to the contact length, and after the tip leaves the far
  face an exponential relaxation onto the friction-only plateau ``μ·L1``.

Both return frozen records holding the arrays and the parameters that made them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "IndentationRecord",
    "InsertionRecord",
    "indentation_record",
    "insertion_record",
    "sneddon_sphere",
    "hertz_sphere",
    "PhantomSpec",
]


def hertz_sphere(h, E_star: float, R: float) -> np.ndarray:
    """Hertz load ``P = (4/3)·E*·√R·h^{3/2}`` (N) at depth ``h`` (m, shape (n,)); 0 for h ≤ 0."""
    h = np.clip(np.asarray(h, dtype=float), 0.0, None)
    return 4.0 / 3.0 * E_star * np.sqrt(R) * h**1.5


def sneddon_sphere(h, E_star: float, R: float) -> np.ndarray:
    """Sneddon's (1965) load (N) for a rigid sphere of radius R (m) at depth ``h`` (m).

    Parametric in the contact radius ``a``:
    ``h = (a/2)·ln((R+a)/(R−a))``, ``P = (E*/2)·[(a²+R²)·ln((R+a)/(R−a)) − 2aR]``.
    Reduces to Hertz for a ≪ R; its stiffness is exactly ``dP/dh = 2E*a``.
    """
    h = np.clip(np.asarray(h, dtype=float), 0.0, None)
    lo, hi = np.zeros_like(h), np.full_like(h, R)
    for _ in range(80):  # bisection on a ∈ (0, R): h(a) is increasing, unbounded at a → R
        a = 0.5 * (lo + hi)
        ha = 0.5 * a * np.log((R + a) / (R - a))
        lo, hi = np.where(ha < h, a, lo), np.where(ha < h, hi, a)
    a = 0.5 * (lo + hi)
    lg = np.log((R + a) / (R - a))
    return 0.5 * E_star * ((a * a + R * R) * lg - 2.0 * a * R)


@dataclass(frozen=True)
class IndentationRecord:
    depth: np.ndarray  #: stage displacement, m, shape (n,), loading then unloading
    force: np.ndarray  #: load, N, shape (n,)
    E: float  #: Pa
    poisson: float
    indenter_radius: float  #: m
    contact_offset: float  #: stage displacement at first contact, m
    depth_max: float  #: maximum depth below contact, m
    model: str


def _positive(name: str, value: float, unit: str) -> None:
    """One-line ValueError unless ``value`` is a finite number > 0 (a record of NaN or of
    a negative modulus would be written as if it were data)."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r}: must be a finite number > 0 {unit}")


def indentation_record(
    E: float,
    poisson: float,
    *,
    indenter_diameter: float = 10e-3,
    depth_max: float = 4e-3,
    contact_offset: float = 0.3e-3,
    spacing: float = 10e-6,
    noise: float = 2e-3,
    baseline: float = 0.0,
    hysteresis: float = 0.0,
    model: str = "sneddon",
    seed: int = 0,
) -> IndentationRecord:
    """Load–unload record of a rigid sphere on an elastic half-space.

    Parameters (SI): ``E`` (Pa) and ``poisson`` of the sample; sphere diameter
    (m); ``depth_max`` below contact (m); ``contact_offset``: stage travel in air
    before contact (m); ``spacing``: stage step between samples (m); ``noise``:
    standard deviation of the force noise (N); ``baseline``: load-cell zero (N);
    ``hysteresis``: loading branch raised by the factor ``1 + k·(1 − (h/h_max)²)``
    (continuous at the turn, unloading stays elastic, as Oliver–Pharr assumes);
    ``model``: "sneddon" (exact sphere) or "hertz" (paraboloid).
    The stage returns to its start, so the record ends with points in air.
    """
    if model not in ("sneddon", "hertz"):
        raise ValueError(f"model = {model!r}: must be 'sneddon' or 'hertz'")
    for name, value in (("E", E), ("indenter_diameter", indenter_diameter)):
        _positive(name, value, "(SI)")
    _positive("depth_max", depth_max, "m")
    _positive("spacing", spacing, "m")
    if not (math.isfinite(poisson) and -1.0 < poisson <= 0.5):
        raise ValueError(f"poisson = {poisson!r}: must be in (-1, 0.5]")
    R = indenter_diameter / 2.0
    E_star = E / (1.0 - poisson**2)
    top = contact_offset + depth_max
    n = int(round(top / spacing))
    up = np.linspace(0.0, top, n + 1)
    stage = np.r_[up, up[-2::-1]]
    h = stage - contact_offset
    law = sneddon_sphere if model == "sneddon" else hertz_sphere
    P = law(h, E_star, R)
    loading = np.arange(stage.size) <= n
    rel = np.clip(h / depth_max, 0.0, 1.0)
    P = np.where(loading, P * (1.0 + hysteresis * (1.0 - rel**2)), P)
    rng = np.random.default_rng(seed)
    P = P + baseline + noise * rng.standard_normal(P.size)
    return IndentationRecord(
        stage, P, float(E), float(poisson), R, contact_offset, depth_max, model
    )


@dataclass(frozen=True)
class InsertionRecord:
    displacement: np.ndarray  #: needle (stage) displacement, m, shape (n,)
    force: np.ndarray  #: insertion force, N, shape (n,)
    gc: float  #: rupture toughness, N/m
    cut_width: float  #: m
    sample_length: float  #: L1, m
    friction_per_length: float  #: μ, N/m of contact length
    contact_offset: float  #: displacement at which the tip meets the sample, m


def insertion_record(
    gc: float,
    needle_diameter: float,
    sample_length: float,
    friction_per_length: float,
    *,
    cut_width: float | None = None,
    contact_offset: float = 5e-3,
    travel: float | None = None,
    relaxation_length: float = 1.5e-3,
    relaxation_amplitude: float | None = None,
    spacing: float = 50e-6,
    noise: float = 5e-3,
    baseline: float = 0.0,
    seed: int = 0,
) -> InsertionRecord:
    """Insertion force through a sample shorter than the insertion.

    With ``s`` the tip's travel inside the sample and ``w`` the cut width
    (default the diameter): ``F = G_c·w + μ·s`` for ``0 ≤ s < L1``; after the tip
    leaves, ``F = μ·L1 + A_r·exp(−(s − L1)/λ)`` with ``A_r`` default ``G_c·w`` (the
    force is continuous at breakthrough and relaxes over ``λ``); 0 before contact.
    Units: ``gc`` N/m, lengths m, ``friction_per_length`` N/m, forces and
    ``noise`` (standard deviation) N.  ``travel`` defaults to
    ``contact_offset + 1.5·sample_length``.
    """
    for name, value in (
        ("gc", gc),
        ("needle_diameter", needle_diameter),
        ("sample_length", sample_length),
        ("spacing", spacing),
    ):
        _positive(name, value, "(SI)")
    if not (math.isfinite(friction_per_length) and friction_per_length >= 0):
        raise ValueError(f"friction_per_length = {friction_per_length!r}: must be >= 0 N/m")
    w = needle_diameter if cut_width is None else cut_width
    L1 = sample_length
    if travel is None:
        travel = contact_offset + 1.5 * L1
    amp = gc * w if relaxation_amplitude is None else relaxation_amplitude
    x = np.linspace(0.0, travel, int(round(travel / spacing)) + 1)
    s = x - contact_offset
    F = np.where(s < 0, 0.0, gc * w + friction_per_length * np.clip(s, 0.0, None))
    after = s >= L1
    F = np.where(after, friction_per_length * L1 + amp * np.exp(-(s - L1) / relaxation_length), F)
    rng = np.random.default_rng(seed)
    F = F + baseline + noise * rng.standard_normal(F.size)
    return InsertionRecord(
        x, F, float(gc), float(w), float(L1), float(friction_per_length), contact_offset
    )


@dataclass(frozen=True)
class PhantomSpec:
    """A phantom's properties and test set-up, for synthetic records (config section).

    SI units; the field metadata give the config keys (``modulus_kPa = 25.6``).
    The paper's numbers (§2.2.2, §3.2) belong in the config file, not here.
    """

    modulus: float = field(metadata={"unit": "kPa", "gt": 0.0})  #: E, Pa
    poisson: float = field(metadata={"gt": -1.0, "le": 0.5})
    indenter_diameter: float = field(metadata={"unit": "mm", "gt": 0.0})  #: m
    indentation_depth: float = field(metadata={"unit": "mm", "gt": 0.0})  #: m, below contact
    toughness: float = field(metadata={"unit": "N_per_m", "gt": 0.0})  #: G_c, N/m
    needle_diameter: float = field(metadata={"unit": "mm", "gt": 0.0})  #: m
    sample_length: float = field(metadata={"unit": "mm", "gt": 0.0})  #: L1, m
    friction_per_length: float = field(metadata={"unit": "N_per_m", "ge": 0.0})  #: μ, N/m
    # numerical settings of the synthetic records (not physics): defaults allowed
    indentation_noise: float = field(default=2e-3, metadata={"unit": "mN", "ge": 0.0})  #: N
    insertion_noise: float = field(default=5e-3, metadata={"unit": "mN", "ge": 0.0})  #: N
    hysteresis: float = field(default=0.15, metadata={"ge": 0.0})
    seed: int = field(default=0, metadata={"ge": 0})

    def __post_init__(self):
        if self.indentation_depth >= self.indenter_diameter:
            raise ValueError("indentation_depth_mm: must be smaller than indenter_diameter_mm")
