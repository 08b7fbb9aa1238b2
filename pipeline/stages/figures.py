"""The figures stage: Fig. 7 (q(s) along the needle) and Fig. 8 (point loads and fits), read
back from the sweep's force tables, the point loads and fits.json. (The needle model's
Fig. 5, 9 and 10 are drawn from its runs: :mod:`pipeline.plot.model`.)"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from pipeline.config import paths
from pipeline.config.io import read_columns
from pipeline.config.schema import Config
from pipeline.loads.fits import evaluate, read_fits
from pipeline.loads.reduce import check_cells
from pipeline.loads.tables import read_loads_table
from pipeline.plot.style import DOUBLE, save, subplots

__all__ = ["fig7", "fig8"]


def fig7(cfg: Config, forces_dir: Path, fits_path: Path, out: Path, diameter: float) -> None:
    """q(s) of one diameter at its sweep depths, one panel per stage the reduction detected.

    Curves are the distributed load; the tip point load (the end pole and the couple's end
    term) is drawn as a marker at the tip, spread over 1 mm (mN/mm = N/m) so it shares the
    axis.
    """
    entry = read_fits(fits_path)["diameters"][paths.diameter_key(diameter)]
    switch = entry["switch_depth_mm"]
    depths = np.asarray(cfg.sweep.depths) * 1e3
    in2 = depths >= switch if switch is not None else np.zeros(depths.shape, bool)
    panels = [
        (depths[~in2], "stage 1: pull at the tip", "lower left"),
        (depths[in2], "stage 2: repulsion at the tip", "upper right"),
    ]
    panels = [p for p in panels if p[0].size]  # only the stages that were detected
    fig, axes = subplots(1, len(panels), width=DOUBLE, aspect=0.36, squeeze=False, sharey=True)
    cmap = matplotlib.colormaps["viridis"]
    for ax, (group, title, corner) in zip(axes[0], panels, strict=True):
        for k, depth in enumerate(group):
            path = forces_dir / f"{paths.depth_tag(depth * 1e-3)}.csv"
            data = read_columns(
                path, ("s_mm", "q_N_per_m"), ("q_distributed_N_per_m", "tip_point_N", "ds_mm")
            )
            if "ds_mm" in data:  # a damaged table is an error, not a wrong curve
                try:
                    check_cells(data["s_mm"] * 1e-3, data["ds_mm"] * 1e-3, depth * 1e-3)
                except ValueError as exc:
                    raise ValueError(f"{path}: {exc}") from None
            q = data.get("q_distributed_N_per_m", data["q_N_per_m"])
            tip_mN = data["tip_point_N"][-1] * 1e3 if "tip_point_N" in data else 0.0
            colour = cmap(k / max(1, len(group) - 1))
            ax.plot(data["s_mm"], q, color=colour, label=f"{depth:.0f} mm")
            ax.plot([depth], [tip_mN], "^" if tip_mN >= 0 else "v", color=colour, ms=4)
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel("arc length from the needle base $s$ (mm)")
        ax.set_title(f"{diameter * 1e3:.2f} mm needle, {title}")
        ax.legend(title="depth (markers: tip point load per mm)", ncols=2, loc=corner)
    axes[0, 0].set_ylabel("load $q$ (N/m), + toward the magnet")
    save(fig, out)


def fig8(cfg: Config, loads_dir: Path, fits_path: Path, out: Path) -> None:
    """F, F2, F1 and X1 against insertion depth, with their fits, for every diameter."""
    fits = read_fits(fits_path)["diameters"]
    fig, axes = subplots(2, 2, width=DOUBLE, aspect=0.6, sharex=True)
    panels = [
        ("F_mN", "$F$ (mN)"),
        ("F2_mN", "$F_2$ (mN)"),
        ("F1_mN", "$F_1$ (mN)"),
        ("X1_mm", "$X_1$ (mm)"),
    ]
    drawn = {key: False for key, _ in panels}
    for k, case in enumerate(cfg.cases):
        colour = f"C{k % 10}"
        tag = paths.diameter_tag(case.diameter)
        cols = read_loads_table(loads_dir / f"{tag}.csv", cfg.sweep.depths)
        entry = fits[paths.diameter_key(case.diameter)]
        dense = np.linspace(entry["depth_range_mm"][0], entry["depth_range_mm"][1], 300)
        fitted = evaluate(entry, dense)
        for ax, (key, label) in zip(axes.flat, panels, strict=True):
            y = cols[key]
            if np.isfinite(y).any():
                drawn[key] = True
                ax.plot(cols["depth_mm"], y, "o", color=colour, label=f"{tag[1:]} mm FE")
            if key in fitted:
                ax.plot(dense, fitted[key], "-", color=colour, lw=1)
            ax.set_ylabel(label)
    for ax, (key, _) in zip(axes.flat, panels, strict=True):
        if not drawn[key]:
            stage = "1" if key == "F_mN" else "2"
            ax.text(
                0.5,
                0.5,
                f"no stage-{stage} depths in this sweep",
                transform=ax.transAxes,
                ha="center",
                va="center",
                color="0.4",
            )
    for ax in axes[1]:
        ax.set_xlabel("insertion depth (mm)")
    for ax, (key, _) in zip(axes.flat, panels, strict=True):
        if drawn[key]:
            ax.legend()
            break
    fig.suptitle(
        "Equivalent point loads (+ toward the magnet): FE points, cubic/linear fits", fontsize=8
    )
    save(fig, out)
