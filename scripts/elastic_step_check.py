"""How the calibrated insertion force of the elastic foundation depends on the insertion
step, with and without the axial shaft term (docs/results.md, "The step is not an input
here"). The 0.38 mm needle of configs/paper_elastic.toml, calibrated on its passive
experiment at the config's β, with the gel FE's K_T and k_a for that needle (26.31 and
9.07 kN/m², docs/tissue.md) stated here so that the script runs without the gel FE.

    .venv/bin/python scripts/elastic_step_check.py
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import needle  # noqa: E402
from pipeline.config.schema import load_config  # noqa: E402

K_T, K_A = 26.31e3, 9.07e3  # N/m², the gel FE's for the 0.38 mm needle (E_T 25.6 kPa, ν 0.49)
STEPS_MM = (0.1, 0.25, 0.5, 1.0, 2.0, 5.0)


def calibrated_force(cfg, axial: str, step_mm: float) -> float:
    case = cfg.cases[0]
    tissue = dataclasses.replace(cfg.tissue, stiffness=K_T, axial_stiffness=K_A)
    opts = dataclasses.replace(cfg.model, increment=step_mm * 1e-3, axial_tissue=axial)
    return needle.force_for(case.diameter, case.passive_exp, tissue, opts, guess=0.02)


def main() -> None:
    cfg = load_config("configs/paper_elastic.toml")
    print("step_mm,P_shaft_term_mN,P_no_axial_term_mN")
    for s in STEPS_MM:
        print(f"{s:g},{calibrated_force(cfg, 'bulk', s) * 1e3:.2f},"
              f"{calibrated_force(cfg, 'none', s) * 1e3:.2f}")


if __name__ == "__main__":
    main()
