"""The gel block: which of its faces are physics and which are a truncation (docs/tissue.md,
"The block: container faces and truncation").

    python scripts/gel_block_study.py [--out results/tissue_foundation/block.csv]
        [--cache build/gel-study] [--d-mm 0.51]

Long (each case is one gel FE solve of 1-4 min of CPU): a script, not a test. For one
needle (default 0.51 mm; E_T = 25.6 kPa, ν_T = 0.49, L = 150 mm), the tip mode (λ from
``tissue.foundation.decay_length``), the rigid translation and the axial mode, in:

* the default domain (one container face at 60 mm, the rest far) and the same with every
  far distance doubled (the truncation: the 2 % target) or with the far mesh finer;
* the known face moved over the paper's 50-70 mm, and to 14 mm (the active set-up), fixed
  or free (physics: reported, not converged away);
* the former reading with every face at 60 mm (PHANTOM_BLOCK), doubled.

Prints a markdown table and writes it as CSV; FE results are cached in ``--cache``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import time
from pathlib import Path

from tissue import foundation as fd
from tissue.gel_fe import (
    GEL_BLOCK,
    GEL_MESH,
    PHANTOM_BLOCK,
    MeshSettings,
    gel_foundation_modes,
)

E_T, NU, E_NEEDLE, L = 25.6e3, 0.49, 190e9, 150e-3


def cases():
    far = GEL_BLOCK
    doubled = dataclasses.replace(far, beyond=2 * far.beyond, above=2 * far.above,
                                  half_width=2 * far.half_width)
    return [
        ("default", far, GEL_MESH),
        ("far distances x 2", doubled, GEL_MESH),
        ("far mesh finer (size_far / 2)", far, dataclasses.replace(GEL_MESH,
                                                                   size_far=GEL_MESH.size_far / 2)),
        ("known face at 50 mm", dataclasses.replace(far, below=50e-3), GEL_MESH),
        ("known face at 70 mm", dataclasses.replace(far, below=70e-3), GEL_MESH),
        ("a fixed face at 14 mm", dataclasses.replace(far, below=14e-3), GEL_MESH),
        ("a free face at 14 mm", dataclasses.replace(far, below=far.above, above=14e-3),
         GEL_MESH),
        ("all faces at 60 mm (PHANTOM_BLOCK)", PHANTOM_BLOCK, MeshSettings()),
        ("all faces at 120 mm", PHANTOM_BLOCK.scaled(2), MeshSettings()),
    ]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="results/tissue_foundation/block.csv")
    p.add_argument("--cache", default="build/gel-study")
    p.add_argument("--d-mm", type=float, default=0.51)
    p.add_argument("--only", type=int, nargs="*", help="case indices to run")
    a = p.parse_args(argv)
    d = a.d_mm * 1e-3
    EI = fd.needle_bending_stiffness(E_NEEDLE, d)
    lam = fd.decay_length(E_T, NU, d, EI)
    rows = []
    for i, (name, block, mesh) in enumerate(cases()):
        if a.only and i not in a.only:
            continue
        c0 = time.process_time()
        tip, uni = gel_foundation_modes(E_T, NU, d, L, modes=[("tip", lam), ("uniform", None)],
                                        block=block, mesh=mesh, cache_dir=a.cache)
        row = {"case": name, "beyond_mm": block.beyond * 1e3, "below_mm": block.below * 1e3,
               "above_mm": block.above * 1e3, "half_width_mm": block.half_width * 1e3,
               "size_far_mm": mesh.size_far * 1e3, "K_T_tip_kN_per_m2": tip.K_T / 1e3,
               "K_T_uniform_kN_per_m2": uni.K_T / 1e3, "k_a_kN_per_m2": tip.k_a / 1e3,
               "n_unknowns": tip.n_unknowns, "cpu_s": round(time.process_time() - c0, 1)}
        rows.append(row)
        print(" | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row.values()),
              flush=True)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
