"""The project's config file: its sections, their checks across sections, and the way back.

Sections owned by the pipeline are defined here; the physics sections by the packages that
use them (fem.Magnet, fem.FemSettings, needle.Tissue, needle.ModelOptions, tissue.PhantomSpec,
pipeline.loads.fits.LoadFitOptions). How a dataclass field appears in the file (units, bounds,
choices) is the engine's business: :mod:`pipeline.config.tomlclass`.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

from pipeline.config.conventions import check_name
from pipeline.config.tomlclass import (
    UNITS,
    ConfigError,
    array_of_tables,
    config_key,
    from_table,
    load_toml,
    table,
    to_table,
)

__all__ = [
    "UNITS",
    "AirCheck",
    "Case",
    "Config",
    "ConfigError",
    "CouplingOptions",
    "Fig10",
    "LoadFitOptions",
    "Sweep",
    "build_config",
    "config_key",
    "from_table",
    "load_config",
    "load_toml",
    "resolved",
    "to_table",
]

_POS = {"gt": 0.0}


@dataclasses.dataclass(frozen=True)
class Case:
    """One needle diameter of the study (a row of the paper's Table 1). SI units."""

    #: Keys of older configs that nothing reads any more: an error that says so, not a
    #: silent pass (a value the user edits must never be ignored).
    REMOVED_KEYS: typing.ClassVar[dict[str, str]] = {
        "bevel_angle_deg": "the bevel acts through [model] cut_angle"
    }

    diameter: float = dataclasses.field(metadata={"unit": "mm", "gt": 0.0, "le": 5e-3})
    insertion_force: float = dataclasses.field(metadata={"unit": "mN", **_POS})
    passive_exp: float | None = dataclasses.field(default=None, metadata={"unit": "mm", "ge": 0.0})
    active_exp: float | None = dataclasses.field(default=None, metadata={"unit": "mm", "ge": 0.0})
    #: The measured arc's tip deflection: needed unless ``[coupling] mode = "self_consistent"``
    #: (the shape then comes from the model) or ``centre_line_csv`` gives the shape.
    arc_tip_deflection: float | None = dataclasses.field(
        default=None, metadata={"unit": "mm", "ge": 0.0}
    )
    #: CSV (columns ``x_mm, y_mm``; relative paths from the repository root) of the FE
    #: needle's centre line, base first; replaces the arc when given (e.g. a shape taken
    #: from the needle model's fig9_shapes.csv).
    centre_line_csv: str | None = None


@dataclasses.dataclass(frozen=True)
class Sweep:
    """Insertion depths solved by the FE stage and the arc they are cut from."""

    depths: tuple[float, ...] = dataclasses.field(metadata={"unit": "mm", **_POS, "min_len": 1})
    arc_length: float = dataclasses.field(metadata={"unit": "mm", **_POS})
    arc_bend: str = dataclasses.field(default="away", metadata={"choices": ("away", "toward")})

    def __post_init__(self):
        d = self.depths
        if any(b <= a for a, b in zip(d, d[1:], strict=False)):
            raise ValueError("depths_mm: must be strictly increasing")
        if d[-1] > self.arc_length * (1 + 1e-12):
            raise ValueError(
                f"depths_mm: deepest depth {d[-1] * 1e3:g} mm exceeds "
                f"arc_length_mm = {self.arc_length * 1e3:g}"
            )


@dataclasses.dataclass(frozen=True)
class AirCheck:
    """The paper's §3.3 in-air bending check of a piano wire near the magnet."""

    diameter: float = dataclasses.field(metadata={"unit": "mm", **_POS})
    length: float = dataclasses.field(metadata={"unit": "mm", **_POS})
    magnet_offset: float = dataclasses.field(metadata={"unit": "mm", **_POS})
    deflection: float = dataclasses.field(metadata={"unit": "mm", "ge": 0.0})
    measured: float = dataclasses.field(metadata={"unit": "mm", "ge": 0.0})
    #: What ``magnet_offset_mm`` is measured to: the magnets' near face, or their centre.
    offset_to: str = dataclasses.field(
        default="near_face", metadata={"choices": ("near_face", "centre")}
    )


@dataclasses.dataclass(frozen=True)
class Fig10:
    """The design study of Fig. 10: fixed actuation forces at given distances from the tip."""

    diameter: float = dataclasses.field(metadata={"unit": "mm", **_POS})
    forces: tuple[float, ...] = dataclasses.field(metadata={"unit": "mN", "ge": 0.0, "min_len": 1})
    distances_from_tip: tuple[float, ...] = dataclasses.field(
        metadata={"unit": "mm", "ge": 0.0, "min_len": 1}
    )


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
    #: Fit stage 1 without a constant term, so F(0) = 0 exactly (a needle of zero length
    #: carries no load) and the fit is valid from zero depth.
    anchor_origin: bool = True
    #: Warn when a fit's RMS residual exceeds this fraction of its data's largest magnitude.
    residual_warn: float = dataclasses.field(default=0.1, metadata={"gt": 0.0})
    #: Warn when the stage split rests on a tip load (|F2| at the switch) below this.
    noise_floor: float = dataclasses.field(default=0.5e-3, metadata={"unit": "mN", "ge": 0.0})
    #: What the needle model takes: the paper's fitted point loads, or the full q(s) of every
    #: solved depth interpolated in depth (``needle.DistributedLoads``; no fits involved).
    mode: str = dataclasses.field(
        default="point_loads", metadata={"choices": ("point_loads", "distributed")}
    )


@dataclasses.dataclass(frozen=True)
class CouplingOptions:
    """Config section ``[coupling]``: where the FE needle's shape comes from.

    mode : "measured_arc" (an arc through ``cases.arc_tip_deflection_mm``) |
        "self_consistent" (the model's own shape, iterated; no measured input).
    max_iterations : model reruns allowed before "not_converged".
    tolerance : m — largest change of the tip deflection at any solved depth.
    relaxation : "aitken" (ω from Aitken's Δ² rule, started at ``relaxation_factor``) |
        "fixed" (ω = ``relaxation_factor``) | "none" (ω = 1).
    relaxation_factor : ω in (0, 1]; min_relaxation : the smallest ω Aitken may take.
    centre_line_step : m — vertex spacing of the centre lines handed to the solver.
    """

    mode: str = dataclasses.field(
        default="measured_arc", metadata={"choices": ("measured_arc", "self_consistent")}
    )
    max_iterations: int = dataclasses.field(default=12, metadata={"ge": 1, "le": 100})
    tolerance: float = dataclasses.field(default=0.05e-3, metadata={"unit": "mm", "gt": 0.0})
    relaxation: str = dataclasses.field(
        default="aitken", metadata={"choices": ("aitken", "fixed", "none")}
    )
    relaxation_factor: float = dataclasses.field(default=1.0, metadata={"gt": 0.0, "le": 1.0})
    min_relaxation: float = dataclasses.field(default=0.1, metadata={"gt": 0.0, "le": 1.0})
    #: At most MAX_CENTRE_LINE_STEP: coarser polylines turn through large angles at their
    #: vertices, which the wire solver reads as tight bends (docs/coupling.md).
    centre_line_step: float = dataclasses.field(
        default=2e-3, metadata={"unit": "mm", "gt": 0.0, "le": 10e-3}
    )


@dataclasses.dataclass(frozen=True)
class Config:
    """A whole study, resolved and validated. Package sections are the packages' own dataclasses."""

    name: str
    cases: tuple[Case, ...]
    sweep: Sweep
    magnets: tuple[Any, ...]
    fem: Any
    tissue: Any
    model: Any
    air_check: AirCheck | None
    fig10: Fig10 | None
    loads: Any = None
    tissue_check: Any = None
    coupling: Any = None
    #: Where E_T came from when ``[tissue]`` names an indentation record (else None).
    tissue_record: Any = None

    def case(self, diameter: float) -> Case:
        from pipeline.config.paths import diameter_tag

        for c in self.cases:
            if diameter_tag(c.diameter) == diameter_tag(diameter):
                return c
        raise KeyError(f"no case with diameter {diameter * 1e3:g} mm")


_SECTIONS = (
    "name",
    "cases",
    "sweep",
    "magnets",
    "fem",
    "loads",
    "tissue",
    "model",
    "air_check",
    "fig10",
    "tissue_check",
    "coupling",
)


#: Sections a self-consistent run never reads, and [fem] keys the wire solver never reads.
IGNORED_BY_SELF_CONSISTENT = ("air_check", "fig10", "tissue_check")
IGNORED_BY_WIRE = ("vtu_depths_mm",)


def _refuse_ignored(raw: dict[str, Any], coupling: CouplingOptions) -> None:
    """A value the chosen mode would ignore is an error, never a silent pass."""
    how = ("delete it, or list it in remove = [...] when the config extends another")
    if coupling.mode == "self_consistent":
        for key in IGNORED_BY_SELF_CONSISTENT:
            if key in raw:
                raise ConfigError(f"{key}: not used when [coupling] mode = \"self_consistent\" "
                                  f"({how})")
    fem = raw.get("fem", {})
    if isinstance(fem, dict) and fem.get("solver") == "wire":
        for key in IGNORED_BY_WIRE:
            if key in fem:
                raise ConfigError(f"fem.{key}: not used by the wire solver, which writes no "
                                  f"fields ({how})")


#: Largest gap (m) between solved depths (and from the base to the first) that
#: ``[loads] mode = "distributed"`` accepts: it interpolates q(s) linearly between solved
#: depths, and the tip load moves with the tip, so coarser sweeps misplace it
#: (docs/needle-model.md, validity limits).
MAX_DISTRIBUTED_DEPTH_GAP = 20e-3


def _check_sweep_uses(raw: dict[str, Any], sweep: Sweep, fem: Any, loads: Any) -> None:
    """vtu_depths_mm must name solved depths; distributed loads need a fine enough sweep."""
    from pipeline.config import paths

    given = raw.get("fem", {}) if isinstance(raw.get("fem"), dict) else {}
    if fem.solver == "fe" and "vtu_depths_mm" in given:
        solved = {paths.depth_tag(d) for d in sweep.depths}
        for d in fem.vtu_depths:
            if paths.depth_tag(d) not in solved:
                raise ConfigError(
                    f"fem.vtu_depths_mm: {d * 1e3:g} mm is not a depth of the sweep "
                    f"(sweep.depths_mm = {[round(x * 1e3, 6) for x in sweep.depths]})"
                )
    if loads.mode == "distributed":
        gaps = [b - a for a, b in zip((0.0, *sweep.depths), sweep.depths, strict=False)]
        if max(gaps) > MAX_DISTRIBUTED_DEPTH_GAP * (1 + 1e-9):
            raise ConfigError(
                f"sweep.depths_mm: gaps up to {max(gaps) * 1e3:g} mm; [loads] mode = "
                f'"distributed" interpolates q(s) between solved depths and needs gaps '
                f"<= {MAX_DISTRIBUTED_DEPTH_GAP * 1e3:g} mm (from 0 to the first depth too)"
            )


def build_config(raw: dict[str, Any]) -> Config:
    """Validate a parsed config file and build the :class:`Config`."""
    from fem import FemSettings, Magnet
    from needle import ModelOptions, Tissue
    from tissue import PhantomSpec

    unknown = sorted(set(raw) - set(_SECTIONS))
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section or key (allowed: {', '.join(_SECTIONS)})")
    name = check_name(raw.get("name"))
    cases = array_of_tables(raw, "cases", Case)
    from pipeline.config import paths
    diameters = [c.diameter for c in cases]
    try:
        paths.check_unique_tags(diameters, paths.diameter_tag, "cases.diameter_mm")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    sweep = table(raw, "sweep", Sweep)
    try:
        paths.check_unique_tags(sweep.depths, paths.depth_tag, "sweep.depths_mm")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    fig10 = table(raw, "fig10", Fig10, required=False)
    tags = {paths.diameter_tag(d) for d in diameters}
    if fig10 is not None and paths.diameter_tag(fig10.diameter) not in tags:
        raise ConfigError(
            f"fig10.diameter_mm = {fig10.diameter * 1e3:g}: must be one of the cases' diameters"
        )
    coupling = table(raw, "coupling", CouplingOptions, required=False) or CouplingOptions()
    _refuse_ignored(raw, coupling)
    if coupling.mode == "measured_arc":
        for i, c in enumerate(cases):
            if c.arc_tip_deflection is None and c.centre_line_csv is None:
                raise ConfigError(
                    f"cases[{i}].arc_tip_deflection_mm: required key is missing (or set "
                    '[coupling] mode = "self_consistent", which needs no measured shape)'
                )
    fem = table(raw, "fem", FemSettings, required=False) or FemSettings()
    loads = table(raw, "loads", LoadFitOptions, required=False) or LoadFitOptions()
    _check_sweep_uses(raw, sweep, fem, loads)
    from pipeline.config.record import split_record

    tissue_raw, record = split_record(raw.get("tissue"))
    return Config(
        name=name,
        cases=cases,
        sweep=sweep,
        magnets=array_of_tables(raw, "magnets", Magnet),
        fem=fem,
        loads=loads,
        tissue=table({"tissue": tissue_raw} if "tissue" in raw else {}, "tissue", Tissue),
        model=table(raw, "model", ModelOptions),
        air_check=table(raw, "air_check", AirCheck, required=False),
        fig10=fig10,
        tissue_check=table(raw, "tissue_check", PhantomSpec, required=False),
        coupling=coupling,
        tissue_record=record,
    )


def load_config(path: str | Path) -> Config:
    """Read, validate and resolve a config file (see configs/paper.toml)."""
    return build_config(load_toml(path))


def resolved(cfg: Config) -> dict[str, Any]:
    """The config back in file form (units in keys), for writing next to results."""
    out: dict[str, Any] = {"name": cfg.name}
    for key in _SECTIONS[1:]:
        value = getattr(cfg, key)
        if value is None:
            continue
        out[key] = [to_table(v) for v in value] if isinstance(value, tuple) else to_table(value)
    if cfg.tissue_record is not None:  # the record, as written: E_T is what it gives
        out["tissue"].pop("youngs_modulus_kPa", None)
        out["tissue"].update(cfg.tissue_record.table())
    if cfg.fem.solver == "wire":  # keys the wire solver never reads are not part of it
        for key in IGNORED_BY_WIRE:
            out["fem"].pop(key, None)
    return out
