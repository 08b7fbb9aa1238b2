"""TOML configuration → frozen dataclasses, with units converted once, here.

A dataclass field declares how it appears in a config file through its metadata:

* ``unit``: the unit of the config value; the key is ``<field>_<unit>`` and the
  value is converted to SI with :data:`UNITS` (``diameter`` with ``unit="mm"``
  is written ``diameter_mm = 0.38`` and stored as 3.8e-4 m);
* ``gt`` / ``ge`` / ``lt`` / ``le``: bounds in SI, checked elementwise;
* ``choices``: the allowed values of a string field.

Field types may be ``float``, ``int``, ``bool``, ``str``, ``tuple[float, ...]``,
another dataclass (a TOML table), ``tuple[SomeDataclass, ...]`` (an array of
tables) or ``X | None`` (optional). Every failure raises :class:`ConfigError`
with a one-line message that names the key by its dotted path in the file.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

__all__ = ["UNITS", "ConfigError", "config_key", "from_table", "load_toml", "to_table"]

#: Factor from a config unit to SI.
UNITS: dict[str, float] = {
    "m": 1.0,
    "mm": 1e-3,
    "um": 1e-6,
    "N": 1.0,
    "mN": 1e-3,
    "Pa": 1.0,
    "kPa": 1e3,
    "GPa": 1e9,
    "T": 1.0,
    "A_per_m": 1.0,
    "kA_per_m": 1e3,
    "N_per_m": 1.0,
    "N_per_m2": 1.0,
    "kN_per_m2": 1e3,
    "deg": math.pi / 180.0,
    "rad": 1.0,
    "s": 1.0,
}


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


def config_key(f: dataclasses.Field) -> str:
    """The key under which field ``f`` is written in a config file."""
    unit = f.metadata.get("unit")
    return f"{f.name}_{unit}" if unit else f.name


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file is a one-line ConfigError."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a config file (give a .toml file)")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None


def _strip_optional(tp: Any) -> tuple[Any, bool]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0], True
    return tp, False


def _describe_bounds(meta: dict, scale: float, unit: str) -> str:
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in meta:
            parts.append(f"{sym} {meta[key] / scale:g}")
    return " and ".join(parts) + (f" {unit}" if unit else "")


def _check_bounds(path: str, value: float, meta: dict, scale: float, unit: str) -> None:
    ok = True
    if "gt" in meta:
        ok &= value > meta["gt"]
    if "ge" in meta:
        ok &= value >= meta["ge"]
    if "lt" in meta:
        ok &= value < meta["lt"]
    if "le" in meta:
        ok &= value <= meta["le"]
    if not ok or not math.isfinite(value):
        shown = value / scale
        raise ConfigError(f"{path} = {shown:g}: must be {_describe_bounds(meta, scale, unit)}")


def _convert_scalar(path: str, raw: Any, tp: Any, meta: dict) -> Any:
    unit = meta.get("unit", "")
    scale = UNITS[unit] if unit else 1.0
    if tp is bool:
        if not isinstance(raw, bool):
            raise ConfigError(f"{path} = {raw!r}: must be true or false")
        return raw
    if tp is str:
        if not isinstance(raw, str):
            raise ConfigError(f"{path} = {raw!r}: must be a string")
        choices = meta.get("choices")
        if choices is not None and raw not in choices:
            raise ConfigError(f"{path} = {raw!r}: must be one of {', '.join(map(repr, choices))}")
        return raw
    if tp is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ConfigError(f"{path} = {raw!r}: must be an integer")
        _check_bounds(path, float(raw), meta, 1.0, "")
        return raw
    if tp is float:
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise ConfigError(
                f"{path} = {raw!r}: must be a number" + (f" in {unit}" if unit else "")
            )
        value = float(raw) * scale
        _check_bounds(path, value, meta, scale, unit)
        return value
    raise TypeError(f"unsupported config field type {tp!r} at {path}")  # programming error


def _convert(path: str, raw: Any, tp: Any, meta: dict) -> Any:
    tp, _ = _strip_optional(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(raw, dict):
            raise ConfigError(f"{path}: must be a table")
        return from_table(tp, raw, path)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if not isinstance(raw, list):
            raise ConfigError(f"{path} = {raw!r}: must be an array")
        if len(args) == 2 and args[1] is Ellipsis:
            elem_types = [args[0]] * len(raw)
        else:
            if len(raw) != len(args):
                raise ConfigError(f"{path}: must have {len(args)} entries, got {len(raw)}")
            elem_types = list(args)
        n_min = meta.get("min_len", 0)
        if len(raw) < n_min:
            raise ConfigError(f"{path}: needs at least {n_min} entries, got {len(raw)}")
        return tuple(
            _convert(f"{path}[{i}]", r, t, meta)
            for i, (r, t) in enumerate(zip(raw, elem_types, strict=True))
        )
    return _convert_scalar(path, raw, tp, meta)


def from_table(cls: type, table: dict[str, Any], path: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table, converting units and checking every key.

    Parameters
    ----------
    cls : dataclass type whose field metadata describe the config keys.
    table : the parsed TOML table.
    path : dotted location of the table in the file, used in error messages.
    """
    prefix = f"{path}." if path else ""
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    by_key = {config_key(f): f for f in fields}
    removed = getattr(cls, "REMOVED_KEYS", {})
    for key in sorted(set(table) & set(removed)):
        raise ConfigError(f"{prefix}{key}: key no longer used ({removed[key]}); delete it")
    unknown = sorted(set(table) - set(by_key))
    if unknown:
        allowed = ", ".join(sorted(by_key))
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key (allowed here: {allowed})")
    kwargs = {}
    for key, f in by_key.items():
        if key not in table:
            has_default = (
                f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            )
            if not has_default:
                raise ConfigError(f"{prefix}{key}: required key is missing")
            continue
        kwargs[f.name] = _convert(prefix + key, table[key], hints[f.name], dict(f.metadata))
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        where = path or cls.__name__
        raise ConfigError(f"{where}: {exc}") from None


def to_table(obj: Any) -> dict[str, Any]:
    """Inverse of :func:`from_table`: a dataclass back to config keys and units."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        unit = f.metadata.get("unit")
        scale = UNITS[unit] if unit else 1.0
        out[config_key(f)] = _back(value, scale)
    return out


def _back(value: Any, scale: float) -> Any:
    if dataclasses.is_dataclass(value):
        return to_table(value)
    if isinstance(value, tuple | list):
        return [_back(v, scale) for v in value]
    if isinstance(value, float):
        return value / scale
    return value


# --------------------------------------------------------------------------
# The project's config file: sections owned by the pipeline are defined here,
# the physics sections by the packages that use them (fem.Magnet,
# fem.FemSettings, needle.Tissue, needle.ModelOptions).
# --------------------------------------------------------------------------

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
    centre_line_step: float = dataclasses.field(
        default=2e-3, metadata={"unit": "mm", "gt": 0.0}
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

    def case(self, diameter: float) -> Case:
        from pipeline.paths import diameter_tag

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


def _name_ok(name: Any) -> bool:
    return isinstance(name, str) and name.replace("-", "").replace("_", "").isalnum()


def _array_of_tables(raw: dict, key: str, cls: type) -> tuple:
    items = raw.get(key)
    if not isinstance(items, list) or not items or not all(isinstance(t, dict) for t in items):
        raise ConfigError(f"{key}: needs at least one [[{key}]] table")
    return tuple(from_table(cls, t, f"{key}[{i}]") for i, t in enumerate(items))


def _table(raw: dict, key: str, cls: type, required: bool = True) -> Any:
    if key not in raw:
        if required:
            raise ConfigError(f"{key}: required section [{key}] is missing")
        return None
    if not isinstance(raw[key], dict):
        raise ConfigError(f"{key}: must be a table [{key}]")
    return from_table(cls, raw[key], key)


def build_config(raw: dict[str, Any]) -> Config:
    """Validate a parsed config file and build the :class:`Config`."""
    from fem import FemSettings, Magnet
    from needle import ModelOptions, Tissue
    from pipeline.fits import LoadFitOptions
    from tissue import PhantomSpec

    unknown = sorted(set(raw) - set(_SECTIONS))
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section or key (allowed: {', '.join(_SECTIONS)})")
    name = raw.get("name")
    if not _name_ok(name):
        raise ConfigError(f"name = {name!r}: must be a string of letters, digits, '-' or '_'")
    cases = _array_of_tables(raw, "cases", Case)
    from pipeline import paths

    diameters = [c.diameter for c in cases]
    try:
        paths.check_unique_tags(diameters, paths.diameter_tag, "cases.diameter_mm")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    sweep = _table(raw, "sweep", Sweep)
    try:
        paths.check_unique_tags(sweep.depths, paths.depth_tag, "sweep.depths_mm")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    fig10 = _table(raw, "fig10", Fig10, required=False)
    tags = {paths.diameter_tag(d) for d in diameters}
    if fig10 is not None and paths.diameter_tag(fig10.diameter) not in tags:
        raise ConfigError(
            f"fig10.diameter_mm = {fig10.diameter * 1e3:g}: must be one of the cases' diameters"
        )
    coupling = _table(raw, "coupling", CouplingOptions, required=False) or CouplingOptions()
    if coupling.mode == "measured_arc":
        for i, c in enumerate(cases):
            if c.arc_tip_deflection is None and c.centre_line_csv is None:
                raise ConfigError(
                    f"cases[{i}].arc_tip_deflection_mm: required key is missing (or set "
                    '[coupling] mode = "self_consistent", which needs no measured shape)'
                )
    return Config(
        name=name,
        cases=cases,
        sweep=sweep,
        magnets=_array_of_tables(raw, "magnets", Magnet),
        fem=_table(raw, "fem", FemSettings, required=False) or FemSettings(),
        loads=_table(raw, "loads", LoadFitOptions, required=False) or LoadFitOptions(),
        tissue=_table(raw, "tissue", Tissue),
        model=_table(raw, "model", ModelOptions),
        air_check=_table(raw, "air_check", AirCheck, required=False),
        fig10=fig10,
        tissue_check=_table(raw, "tissue_check", PhantomSpec, required=False),
        coupling=coupling,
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
    return out
