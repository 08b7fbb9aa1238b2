"""Benchmark of the design tool: wall time of `design actuator` (both modes), best of 3.

Target: ≤ 2 s per design on this machine (issue 13). Run from the repository root:
``python bench/bench_design.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline import design  # noqa: E402
from pipeline.config import load_config  # noqa: E402
from pipeline.paths import DEFAULT_CONFIG  # noqa: E402

CASES = (
    ("find the force, 10 mm from the tip, toward the bevel", {"distance": 10e-3}, 50e-3),
    ("find the force, at the tip, toward the magnet", {"distance": 0.0, "toward": "magnet"}, 40e-3),
    ("find the distance, 20 mN toward the bevel", {"force": 20e-3}, 50e-3),
)


def main() -> int:
    cfg = load_config(DEFAULT_CONFIG)
    for label, kw, target in CASES:
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            rec = design.design_actuator(cfg, 0.38e-3, target, **kw)
            best = min(best, time.perf_counter() - t0)
        print(f"{label}: {best:.2f} s ({rec['evaluations']} model runs; force "
              f"{rec['force_mN']:.3f} mN at {rec['distance_from_tip_mm']:.3f} mm, tip "
              f"{rec['achieved_tip_mm']:.3f} mm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
