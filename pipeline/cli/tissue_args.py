"""The options of ``python -m pipeline tissue ...`` (:mod:`pipeline.cli.tissue`): the
argparse parser of its sub-commands and the allowed range of every numeric option."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["check_options", "parser"]


def parser(commands: dict[str, Callable[[argparse.Namespace], int]],
           description: str) -> argparse.ArgumentParser:
    """The sub-commands' options; ``commands`` maps each sub-command to its function."""
    p = argparse.ArgumentParser(prog="python -m pipeline tissue", description=description)
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("synth-indentation", help="write a synthetic sphere load-unload record")
    s.add_argument("out", help="output CSV (depth_mm, force_N)")
    s.add_argument("--E-kPa", dest="E_kPa", type=float, required=True)
    s.add_argument("--poisson", type=float, required=True)
    s.add_argument("--diameter-mm", type=float, default=10.0, help="sphere diameter (default 10)")
    s.add_argument("--depth-mm", type=float, required=True, help="maximum depth below contact")
    s.add_argument(
        "--contact-offset-mm", type=float, default=0.3, help="travel in air before contact"
    )
    s.add_argument("--spacing-um", type=float, default=10.0, help="stage step between samples")
    s.add_argument("--noise-mN", type=float, default=2.0, help="force noise (standard deviation)")
    s.add_argument("--hysteresis", type=float, default=0.0)
    s.add_argument("--model", choices=("sneddon", "hertz"), default="sneddon")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=commands["synth-indentation"])

    s = sub.add_parser("synth-insertion", help="write a synthetic insertion record")
    s.add_argument("out", help="output CSV (displacement_mm, force_N)")
    s.add_argument("--gc-N-per-m", dest="gc_N_per_m", type=float, required=True)
    s.add_argument("--diameter-mm", type=float, required=True)
    s.add_argument("--sample-length-mm", type=float, required=True)
    s.add_argument(
        "--friction-N-per-m",
        dest="friction_N_per_m",
        type=float,
        required=True,
        help="friction per unit contact length",
    )
    s.add_argument("--contact-offset-mm", type=float, default=5.0)
    s.add_argument(
        "--travel-mm", type=float, default=None, help="default contact + 1.5 x sample length"
    )
    s.add_argument("--relaxation-mm", type=float, default=1.5)
    s.add_argument("--spacing-um", type=float, default=50.0)
    s.add_argument("--noise-mN", type=float, default=5.0)
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=commands["synth-insertion"])

    s = sub.add_parser("modulus", help="Young's modulus by Oliver-Pharr from depth_mm, force_N")
    s.add_argument("record")
    s.add_argument("--poisson", type=float, required=True)
    s.add_argument("--diameter-mm", type=float, default=10.0, help="sphere diameter (default 10)")
    s.add_argument("--indenter-modulus-GPa", dest="indenter_modulus_GPa", type=float, default=None)
    s.add_argument("--indenter-poisson", type=float, default=None)
    s.add_argument("--area", choices=("sphere", "paraboloid"), default="sphere")
    s.add_argument("--unload-fraction", type=float, default=0.8)
    s.add_argument("--contact-mm", type=float, default=None, help="known contact displacement")
    s.add_argument("--drop-nan", action="store_true")
    s.add_argument("--out", help="result JSON")
    s.add_argument("--plot", help="figure PNG (and PDF)")
    s.add_argument("--no-pdf", action="store_true")
    s.set_defaults(func=commands["modulus"])

    s = sub.add_parser(
        "toughness", help="rupture toughness (Eqs. 15-17) from displacement_mm, force_N"
    )
    s.add_argument("record")
    s.add_argument("--sample-length-mm", type=float, required=True)
    s.add_argument("--diameter-mm", type=float, required=True, help="needle diameter")
    s.add_argument("--cut-width-mm", type=float, default=None, help="default: the diameter")
    s.add_argument("--contact-mm", type=float, default=None, help="known contact displacement")
    s.add_argument("--sort", action="store_true", help="sort rows by displacement")
    s.add_argument("--drop-nan", action="store_true")
    s.add_argument("--out", help="result JSON")
    s.add_argument("--plot", help="figure PNG (and PDF)")
    s.add_argument("--no-pdf", action="store_true")
    s.set_defaults(func=commands["toughness"])

    s = sub.add_parser(
        "paper-check", help="synthetic records from [tissue_check] through both chains"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--outdir", required=True)
    s.add_argument("--no-pdf", action="store_true")
    s.set_defaults(func=commands["paper-check"])

    s = sub.add_parser("recovery", help="recovery errors of both chains over seeds (CSV)")
    s.add_argument("--config", required=True)
    s.add_argument("--seeds", type=int, default=100)
    s.add_argument("--out", required=True, help="output CSV")
    s.set_defaults(func=commands["recovery"])
    return p


#: Allowed ranges of the numeric options, by argparse dest: (operator, bound).
_BOUNDS = {
    "E_kPa": (">", 0.0),
    "poisson": ("in", (-1.0, 0.5)),
    "diameter_mm": (">", 0.0),
    "depth_mm": (">", 0.0),
    "contact_offset_mm": (">=", 0.0),
    "spacing_um": (">", 0.0),
    "noise_mN": (">=", 0.0),
    "hysteresis": (">=", 0.0),
    "gc_N_per_m": (">", 0.0),
    "sample_length_mm": (">", 0.0),
    "friction_N_per_m": (">=", 0.0),
    "travel_mm": (">", 0.0),
    "relaxation_mm": (">", 0.0),
    "indenter_modulus_GPa": (">", 0.0),
    "indenter_poisson": ("in", (-1.0, 0.5)),
    "unload_fraction": ("in", (0.0, 1.0)),
    "cut_width_mm": (">", 0.0),
    "contact_mm": (">=", 0.0),
    "seeds": (">=", 1),
    "seed": (">=", 0),
}


def _option(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def check_options(args: argparse.Namespace) -> None:
    """One-line ValueError for a numeric option that is not finite or out of its range."""
    for dest, (op, bound) in _BOUNDS.items():
        value = getattr(args, dest, None)
        if value is None:
            continue
        if not math.isfinite(value):
            raise ValueError(f"{_option(dest)} = {value}: must be a finite number")
        if op == "in":
            lo, hi = bound
            ok, text = lo < value <= hi, f"in ({lo:g}, {hi:g}]"
        elif op == ">":
            ok, text = value > bound, f"> {bound:g}"
        else:
            ok, text = value >= bound, f">= {bound:g}"
        if not ok:
            raise ValueError(f"{_option(dest)} = {value:g}: must be {text}")
