"""The evaluation models a study can run: each maps one sample of inputs to tip deflections.

A model declares the inputs it understands (name with its unit, the range it accepts),
the settings its ``[model]`` table may hold, and two functions:

* ``setup(settings, root) -> context``: everything fixed over the study (base config,
  fits, ...), built once in the client and shipped to the workers; it must pickle;
* ``evaluate(context, inputs) -> {output name: value}``: one evaluation, a pure function
  of its arguments (the study runner caches and parallelises it).

Outputs are named ``tip_d0.38_mm`` (the active tip deflection at the final depth of the
0.38 mm needle, mm, positive on the bevel side as in Table 1, negative on the magnet's
side) plus auxiliary columns (``P_d0.38_mN``). ``targets(context)`` lists the
(diameter mm, output name, measured active deflection mm) the analyses report.

Models: ``toy`` (a closed-form function for the runner's tests), ``needle`` (the insertion
model with the shipped FE fits: needle-side inputs only). fem/ and needle/ know nothing
of studies; this module is glue, like the rest of pipeline/.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["MODELS", "Model", "evaluate", "model_code_hash"]

_INF = math.inf


@dataclass(frozen=True)
class Model:
    """A study's evaluation model (see the module docstring)."""

    name: str
    #: input name -> (lowest, highest) value the model accepts (open bounds, input units)
    inputs: dict[str, tuple[float, float]]
    #: allowed [model] keys -> their default (None: required)
    settings: dict[str, Any]
    setup: Callable[[dict, Path], dict]
    evaluate: Callable[[dict, dict], dict[str, float]]
    targets: Callable[[dict], list[tuple[float, str, float | None]]]
    #: source files whose text goes into the cache key (paths from the repository root)
    code: tuple[str, ...]
    #: a short description for docs/studies.md and error messages
    about: str = ""


def tip_name(diameter_mm: float) -> str:
    return f"tip_d{diameter_mm:.2f}_mm"


# --------------------------------------------------------------------- toy ---
# y = Σ c_k x_k + b x_1 x_last: linear in each input apart from one interaction, so its
# Morris measures are known in closed form and, with normal inputs and b = 0, so is its
# output distribution (a normal with mean Σ c_k μ_k and variance Σ c_k² σ_k²).

_TOY_INPUTS = {f"x{k}": (-_INF, _INF) for k in range(1, 7)}


def _toy_setup(settings: dict, root: Path) -> dict:
    coef = settings["coefficients"]
    if not (isinstance(coef, list) and coef and all(isinstance(c, int | float) for c in coef)):
        raise ValueError("model.coefficients: must be a non-empty list of numbers")
    return {
        "coefficients": [float(c) for c in coef],
        "interaction": float(settings["interaction"]),
        "sleep_s": float(settings["sleep_s"]),
        "active_exp_mm": float(settings["active_exp_mm"]),
    }


def _toy_evaluate(ctx: dict, x: dict) -> dict[str, float]:
    if ctx["sleep_s"] > 0:
        time.sleep(ctx["sleep_s"])  # stands in for an expensive model (resume tests)
    names = sorted(x, key=lambda n: int(n[1:]))
    vals = [x[n] for n in names]
    coef = ctx["coefficients"] + [0.0] * max(0, len(vals) - len(ctx["coefficients"]))
    y = sum(c * v for c, v in zip(coef, vals, strict=False))
    y += ctx["interaction"] * vals[0] * vals[-1]
    return {tip_name(1.0): y}


def _toy_targets(ctx: dict) -> list[tuple[float, str, float | None]]:
    return [(1.0, tip_name(1.0), ctx["active_exp_mm"])]


TOY = Model(
    name="toy",
    inputs=_TOY_INPUTS,
    settings={"coefficients": [3.0, 2.0, 1.0], "interaction": 0.0, "sleep_s": 0.0,
              "active_exp_mm": 0.0},
    setup=_toy_setup,
    evaluate=_toy_evaluate,
    targets=_toy_targets,
    code=("pipeline/study_models.py",),
    about="y = sum c_k x_k + b x_1 x_n (closed form; for the runner's tests)",
)


# ------------------------------------------------------------------ needle ---
# The insertion model fed by fixed FE fits. Per sample: the tissue and model options
# take the sampled values, P is recalibrated per diameter so that the passive experiment
# is fitted exactly at the sampled β (needle.force_for: the calibrated family), and the
# active needle is simulated with the fits.

_NEEDLE_INPUTS = {
    "K_T_kN_per_m2": (0.0, _INF),
    "nu_T": (-1.0, 0.5),
    "increment_mm": (0.0, 150.0),
    "beta_deg": (0.0, 89.0),
}


def _needle_setup(settings: dict, root: Path) -> dict:
    import needle
    from pipeline.config import load_config, resolved

    cfg_path = _rooted(settings["config"], root)
    fits_path = _rooted(settings["fits"], root)
    cfg = load_config(cfg_path)
    missing = [c for c in cfg.cases if c.passive_exp is None]
    if missing:
        raise ValueError(f"model.config = {settings['config']!r}: every case needs "
                         "passive_exp_mm (P is recalibrated on it)")
    fits = [needle.load_fits(fits_path, c.diameter) for c in cfg.cases]
    return {
        "cfg": cfg,
        "fits": fits,
        # what the cache key must see: the resolved config and the fits' bytes
        "fingerprint": {"config": resolved(cfg),
                        "fits_sha256": hashlib.sha256(fits_path.read_bytes()).hexdigest()},
    }


def needle_options(cfg, x: dict):
    """(Tissue, ModelOptions) of a base config with the sampled needle-side inputs."""
    tissue, opts = cfg.tissue, cfg.model
    if "K_T_kN_per_m2" in x:
        tissue = dataclasses.replace(tissue, stiffness=x["K_T_kN_per_m2"] * 1e3)
    if "nu_T" in x:
        tissue = dataclasses.replace(tissue, poisson_ratio=x["nu_T"])
    if "increment_mm" in x:
        opts = dataclasses.replace(opts, increment=x["increment_mm"] * 1e-3)
    if "beta_deg" in x:
        beta = x["beta_deg"] if opts.cut_angle_unit == "deg" else math.radians(x["beta_deg"])
        opts = dataclasses.replace(opts, cut_angle=beta)
    return tissue, opts


def active_tips(cfg, tissue, opts, loads) -> dict[str, float]:
    """Recalibrate P per case on its passive experiment, then the active tip (mm, + bevel).

    loads : one actuation per case of ``cfg`` (``needle.FitLoads`` or same interface).
    """
    import needle

    out = {}
    for case, act in zip(cfg.cases, loads, strict=True):
        d_mm = case.diameter * 1e3
        P = needle.force_for(case.diameter, case.passive_exp, tissue, opts)
        res = needle.simulate(case.diameter, P, tissue, opts, actuation=act)
        out[tip_name(d_mm)] = float(opts.bevel_sign * res.tip_deflection[-1] * 1e3)
        out[f"P_d{d_mm:.2f}_mN"] = P * 1e3
    return out


def _needle_evaluate(ctx: dict, x: dict) -> dict[str, float]:
    cfg = ctx["cfg"]
    tissue, opts = needle_options(cfg, x)
    return active_tips(cfg, tissue, opts, ctx["fits"])


def _needle_targets(ctx: dict) -> list[tuple[float, str, float | None]]:
    return [(c.diameter * 1e3, tip_name(c.diameter * 1e3),
             None if c.active_exp is None else c.active_exp * 1e3) for c in ctx["cfg"].cases]


NEEDLE = Model(
    name="needle",
    inputs=_NEEDLE_INPUTS,
    settings={"config": "configs/paper.toml", "fits": "results/loads/fits.json"},
    setup=_needle_setup,
    evaluate=_needle_evaluate,
    targets=_needle_targets,
    code=("pipeline/study_models.py", "needle/__init__.py", "needle/calibrate.py",
          "needle/insertion.py", "needle/loads.py", "needle/params.py", "needle/ritz.py"),
    about="the insertion model with fixed FE fits; P recalibrated per sample on passive data",
)

MODELS: dict[str, Model] = {m.name: m for m in (TOY, NEEDLE)}


def _rooted(path: str, root: Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else root / p


def model_code_hash(model: Model, root: Path) -> str:
    """SHA-256 over the model's source files: a code change invalidates its cached results."""
    h = hashlib.sha256()
    for rel in model.code:
        h.update(rel.encode())
        h.update((root / rel).read_bytes())
    return h.hexdigest()


def evaluate(model_name: str, context: dict, inputs: dict[str, float]) -> dict[str, float]:
    """One evaluation of model ``model_name`` (module level, so Dask workers can import it)."""
    return MODELS[model_name].evaluate(context, inputs)
