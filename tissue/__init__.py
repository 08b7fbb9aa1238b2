"""Characterisation of a soft gel or tissue from two bench tests (paper §2.2.2).

* :mod:`tissue.indentation`: Young's modulus from a spherical indentation
  load–unload record by Oliver–Pharr;
* :mod:`tissue.toughness`: rupture toughness G_c from a needle insertion force
  record through a sample shorter than the insertion (Eqs. 15–17);
* :mod:`tissue.synthetic`: records with known answers for tests and demos;
* :mod:`tissue.recovery`, :mod:`tissue.report`: how well both chains recover known
  values, and the results as unit-suffixed reports.

Why a package of its own and not part of ``needle/``: these tools characterise
a material from measured records, they simulate no needle.  Their outputs (E,
G_c) are *inputs* of the needle model, written to a config by a person, and a
user characterising a new gel needs them without the FE or the beam model.
Keeping them apart keeps ``needle/`` free of record-parsing code and lets
``tissue`` depend on numpy and scipy only.  It imports neither ``fem``,
``needle`` nor ``pipeline``.

SI units for all inputs and outputs.
"""

from tissue.indentation import IndentationResult, clean_indentation, oliver_pharr, youngs_modulus
from tissue.synthetic import (
    IndentationRecord,
    InsertionRecord,
    PhantomSpec,
    hertz_sphere,
    indentation_record,
    insertion_record,
    sneddon_sphere,
)
from tissue.toughness import ToughnessResult, clean_insertion, rupture_toughness

__all__ = [
    "IndentationRecord",
    "IndentationResult",
    "InsertionRecord",
    "PhantomSpec",
    "ToughnessResult",
    "clean_indentation",
    "clean_insertion",
    "hertz_sphere",
    "indentation_record",
    "insertion_record",
    "oliver_pharr",
    "rupture_toughness",
    "sneddon_sphere",
    "youngs_modulus",
]
