"""Figures say what is there: Fig. 7's panels follow the detected stages, Fig. 8 marks the
panels that have no data."""

import numpy as np
import pytest

from pipeline.config import paths
from pipeline.config.io import write_csv, write_json
from pipeline.config.schema import LoadFitOptions, load_config
from pipeline.loads.fits import fit_diameter, fits_document
from pipeline.loads.tables import LOADS_COLUMNS, read_loads_table
from pipeline.plot import style as plotting
from pipeline.stages import figures


@pytest.fixture
def drawn(monkeypatch):
    figs = []

    def keep(fig, path, pdf=True):
        figs.append(fig)

    monkeypatch.setattr(figures, "save", keep)
    yield figs
    for fig in figs:
        plotting.plt.close(fig)


def sweep(tmp_path, stages):
    """Smoke config (depths 75, 150 mm) with force tables and a loads table of ``stages``."""
    cfg = load_config(paths.CONFIGS / "smoke.toml")
    forces = tmp_path / "forces" / "d0.38"
    rows = []
    for depth, stage in zip(cfg.sweep.depths, stages, strict=True):
        d = depth * 1e3
        s = np.arange(0.5, d, 1.0)
        write_csv(
            forces / f"{paths.depth_tag(depth)}.csv",
            ["s_mm", "q_N_per_m"],
            zip(s, 0 * s, strict=True),
        )
        if stage == 1:
            rows.append([d, 1, 0.2 * d, None, None, None, 0.0, 1])
        else:
            rows.append([d, 2, None, 30.0, -10.0 + 0.01 * d, 50.0, 0.0, 1])
    loads = tmp_path / "loads" / "d0.38.csv"
    write_csv(loads, LOADS_COLUMNS, rows)
    entry = fit_diameter(read_loads_table(loads, cfg.sweep.depths), 0.38, LoadFitOptions())
    write_json(tmp_path / "loads" / "fits.json", fits_document([entry]))
    return cfg, forces, tmp_path / "loads"


@pytest.mark.parametrize(
    "stages, titles",
    [((1, 2), ["stage 1", "stage 2"]), ((2, 2), ["stage 2"]), ((1, 1), ["stage 1"])],
)
def test_fig7_panels_follow_the_detected_stages(tmp_path, drawn, stages, titles):
    cfg, forces, loads = sweep(tmp_path, stages)
    figures.fig7(cfg, forces, loads / "fits.json", tmp_path / "f7.png", 0.38e-3)
    (fig,) = drawn
    got = [ax.get_title() for ax in fig.axes]
    assert len(got) == len(titles)
    assert all(t in g for t, g in zip(titles, got, strict=True)), got


def test_fig8_marks_empty_panels(tmp_path, drawn):
    cfg, _, loads = sweep(tmp_path, (2, 2))  # no stage-1 depth: the F panel is empty
    figures.fig8(cfg, loads, loads / "fits.json", tmp_path / "f8.png")
    (fig,) = drawn
    notes = {ax.get_ylabel(): [t.get_text() for t in ax.texts] for ax in fig.axes}
    assert notes["$F$ (mN)"] == ["no stage-1 depths in this sweep"]
    assert notes["$F_1$ (mN)"] == []
