"""E_T from the gel's own indentation record, named by a config instead of a number.

``[tissue] youngs_modulus_record = "path/to/indentation.csv"`` (columns ``depth_mm,
force_N``, load then unload; relative paths from the repository root) replaces
``youngs_modulus_kPa``: E_T is what :func:`tissue.modulus.modulus_of_record` extracts from
it, with the same fit window and checks as ``python -m pipeline tissue modulus`` at its
defaults (the unloading points down to 20 % of the peak, a sphere's contact area), read
with the config's own ``poisson_ratio`` (E ∝ 1 − ν², a rigid indenter) and a sphere of
``indenter_diameter_mm`` (default 10 mm, the paper's §2.2.2).  The record is a file the
config names (:mod:`pipeline.config.files`): make lists it as a prerequisite and the stamps
of the stages that read E_T hash it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.config import paths
from pipeline.config.tomlclass import ConfigError

__all__ = ["INDENTER_KEY", "NUMBER_KEY", "RECORD_KEY", "TissueRecord", "split_record"]

RECORD_KEY = "youngs_modulus_record"
NUMBER_KEY = "youngs_modulus_kPa"
INDENTER_KEY = "indenter_diameter_mm"
#: The paper's indenter (§2.2.2): a 10 mm sphere; ``tissue modulus``'s default too.
DEFAULT_INDENTER_MM = 10.0


@dataclass(frozen=True)
class TissueRecord:
    """The record E_T came from (as written in the config) and what it gave, SI."""

    path: str  #: as written (relative to the repository root unless absolute)
    indenter_diameter: float  #: m
    youngs_modulus: float  #: Pa, extracted

    @property
    def file(self) -> Path:
        return paths.user_file(self.path)

    def table(self) -> dict[str, Any]:
        """The config keys it came from, for the resolved config."""
        return {RECORD_KEY: self.path, INDENTER_KEY: self.indenter_diameter * 1e3}


def _where(key: str) -> str:
    return f"tissue.{key}"


def split_record(tissue: Any) -> tuple[Any, TissueRecord | None]:
    """``[tissue]`` as the needle model's table (``youngs_modulus_kPa`` from the record when
    the config names one) and the record, or ``(tissue, None)`` when it names none.

    One-line :class:`ConfigError` naming the field: both keys at once, a record path that
    is not a string or names no file, a record that is not an indentation curve, an
    indenter diameter without a record or not > 0."""
    if not isinstance(tissue, dict):
        return tissue, None
    if RECORD_KEY not in tissue:
        if INDENTER_KEY in tissue:
            raise ConfigError(f"{_where(INDENTER_KEY)}: only used with {_where(RECORD_KEY)} "
                              "(the sphere the record was measured with)")
        return tissue, None
    if NUMBER_KEY in tissue:
        raise ConfigError(f"{_where(NUMBER_KEY)}, {_where(RECORD_KEY)}: give one, not both "
                          "(E_T is either a number or what the indentation record gives)")
    where = _where(RECORD_KEY)
    path = tissue[RECORD_KEY]
    if not isinstance(path, str) or not path.strip():
        raise ConfigError(f"{where} = {path!r}: must be the path of a CSV file "
                          "(depth_mm, force_N)")
    diameter_mm = tissue.get(INDENTER_KEY, DEFAULT_INDENTER_MM)
    if isinstance(diameter_mm, bool) or not isinstance(diameter_mm, int | float) \
            or not 0 < diameter_mm < float("inf"):
        raise ConfigError(f"{_where(INDENTER_KEY)} = {diameter_mm!r}: must be a number > 0")
    nu = tissue.get("poisson_ratio")
    if isinstance(nu, bool) or not isinstance(nu, int | float) or not -1.0 < nu < 0.5:
        raise ConfigError(f"tissue.poisson_ratio = {nu!r}: needed in (-1, 0.5) to read "
                          f"{where} (E_T = (1 - nu^2) E_r)")
    file = paths.user_file(path)
    if not file.is_file():
        raise ConfigError(f"{where}: {file}: file not found")
    from tissue.modulus import modulus_of_record

    try:
        res = modulus_of_record(file, poisson=float(nu),
                                indenter_diameter=float(diameter_mm) * 1e-3)
    except ValueError as exc:
        raise ConfigError(f"{where}: {path}: not an indentation curve: {exc}") from None
    record = TissueRecord(path, float(diameter_mm) * 1e-3, float(res.E))
    rest = {k: v for k, v in tissue.items() if k not in (RECORD_KEY, INDENTER_KEY)}
    return {**rest, NUMBER_KEY: record.youngs_modulus / 1e3}, record
