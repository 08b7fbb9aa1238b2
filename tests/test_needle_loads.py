"""The FE fits file (fits.json) loader and the actuation loads it produces."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from needle import LoadsError, ModelOptions, PointLoads, Tissue, load_fits, simulate

GOOD = {
    "convention": "numpy.polynomial.Polynomial(coef)(depth_mm), coef ascending",
    "sign": "positive toward the magnet (+y)",
    "diameters": {
        "0.38": {
            "diameter_mm": 0.38,
            "depth_range_mm": [0.0, 150.0],
            "switch_depth_mm": 85.0,
            "stage1": {"F_mN": [0.0, 0.05, 0.0, 0.0]},
            "stage2": {
                "F1_mN": [6.0, 0.01, 0.0, 0.0],
                "F2_mN": [-9.0, 0.02, 0.0, 0.0],
                "X1_mm": [10.0, 0.2],
            },
            "residual_rms": {"F_mN": 0.1, "F1_mN": 0.1, "F2_mN": 0.1, "X1_mm": 0.5},
        }
    },
}


def _write(tmp_path, obj) -> str:
    p = tmp_path / "fits.json"
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return p


def _small_model(depth: float, n_elements: int) -> tuple[Tissue, ModelOptions]:
    """The paper's gel and needle on a coarse, fast discretisation (SI units)."""
    tissue = Tissue(
        stiffness=4830.0, youngs_modulus=22.29e3, poisson_ratio=0.49, rupture_toughness=143.4
    )
    opts = ModelOptions(
        youngs_modulus=190e9,
        cut_angle=0.75,
        cut_angle_unit="deg",
        depth=depth,
        increment=5e-3,
        n_elements=n_elements,
    )
    return tissue, opts


def test_stages_and_units(tmp_path):
    fits = load_fits(_write(tmp_path, GOOD), 0.38e-3)
    x, f = fits(50e-3)  # stage 1: F at the tip
    np.testing.assert_allclose(x, [50e-3])
    np.testing.assert_allclose(f, [0.05 * 50 * 1e-3])
    x, f = fits(100e-3)  # stage 2: F1 at X1 (from the base), F2 at the tip
    np.testing.assert_allclose(x, [(10.0 + 0.2 * 100) * 1e-3, 100e-3])
    np.testing.assert_allclose(f, [(6.0 + 0.01 * 100) * 1e-3, (-9.0 + 0.02 * 100) * 1e-3])
    assert fits.stage(84.999e-3) == 1 and fits.stage(85e-3) == 2


def test_never_switching(tmp_path):
    raw = copy.deepcopy(GOOD)
    raw["diameters"]["0.38"].update(switch_depth_mm=None, stage2=None)
    fits = load_fits(_write(tmp_path, raw), 0.38e-3)
    assert fits.stage(0.15) == 1


def test_fit_loads_equal_the_same_point_loads(tmp_path):
    """A constant stage-1 fit is the same actuation as a fixed tip load."""
    raw = copy.deepcopy(GOOD)
    raw["diameters"]["0.38"].update(switch_depth_mm=None, stage2=None, stage1={"F_mN": [3.0]})
    fits = load_fits(_write(tmp_path, raw), 0.38e-3)
    tissue, opts = _small_model(depth=0.1, n_elements=6)
    a = simulate(0.38e-3, 10e-3, tissue, opts, actuation=fits)
    b = simulate(0.38e-3, 10e-3, tissue, opts, actuation=PointLoads((3e-3,), (0.0,)))
    np.testing.assert_allclose(a.tip_deflection, b.tip_deflection, rtol=1e-12)


def _broken(mutate):
    raw = copy.deepcopy(GOOD)
    mutate(raw["diameters"]["0.38"])
    return raw


@pytest.mark.parametrize(
    ("content", "field"),
    [
        ("{not json", "not valid JSON"),
        ({"convention": "x"}, "diameters"),
        (_broken(lambda b: b.pop("switch_depth_mm")), "switch_depth_mm"),
        (_broken(lambda b: b.update(depth_range_mm=[150.0, 0.0])), "depth_range_mm"),
        (_broken(lambda b: b.update(depth_range_mm="0-150")), "depth_range_mm"),
        (_broken(lambda b: b["stage1"].update(F_mN=[])), "stage1.F_mN"),
        (_broken(lambda b: b["stage2"].update(X1_mm=["a"])), "stage2.X1_mm"),
        (_broken(lambda b: b["stage2"].pop("F2_mN")), "stage2.F2_mN"),
        (_broken(lambda b: b.update(stage2=None)), "stage2"),
        (_broken(lambda b: b.update(stage1=None)), "stage1"),
    ],
)
def test_malformed_files_name_the_field(tmp_path, content, field):
    with pytest.raises(LoadsError, match=field) as err:
        load_fits(_write(tmp_path, content), 0.38e-3)
    assert "\n" not in str(err.value)


def test_missing_file_and_diameter(tmp_path):
    with pytest.raises(LoadsError, match="not found"):
        load_fits(tmp_path / "nope.json", 0.38e-3)
    with pytest.raises(LoadsError, match=r"diameters\.0\.51.*have: 0\.38"):
        load_fits(_write(tmp_path, GOOD), 0.51e-3)


def test_depth_range_must_cover_the_insertion(tmp_path):
    raw = _broken(lambda b: b.update(depth_range_mm=[0.0, 120.0]))
    fits = load_fits(_write(tmp_path, raw), 0.38e-3)
    fits.check_covers(1e-3, 0.120 + 1e-7)  # within the tolerance
    with pytest.raises(LoadsError, match=r"depth_range_mm = \[0, 120\].*150"):
        fits.check_covers(1e-3, 0.150)


def test_below_the_fitted_range_the_loads_ramp_from_zero(tmp_path):
    raw = _broken(
        lambda b: b.update(depth_range_mm=[10.0, 150.0], switch_depth_mm=5.0, stage1=None,
                           stage2={**b["stage2"], "X1_mm": [0.0, 0.5]})  # X1 on the needle
    )
    fits = load_fits(_write(tmp_path, raw), 0.38e-3)
    fits.check_covers(1e-3, 0.150)  # starts in stage 2 at 10 mm: shallower depths allowed
    x10, f10 = fits(10e-3)
    x4, f4 = fits(4e-3)
    np.testing.assert_allclose(f4, 0.4 * f10)
    assert x4[-1] == 4e-3 and x4[0] <= 4e-3


def test_below_the_fitted_range_an_x1_beyond_the_short_needle_acts_at_its_tip(tmp_path):
    """Stage 2 from the first solved depth (10 mm) with X1 = 9.64 mm there: at 1 mm, F1 acts
    at the tip (clipped, as within the tolerance), not an error; a fit off the needle at
    the depth it is evaluated at is still refused."""
    raw = _broken(
        lambda b: b.update(depth_range_mm=[10.0, 150.0], switch_depth_mm=5.0, stage1=None,
                           stage2={**b["stage2"], "X1_mm": [9.64]})
    )
    fits = load_fits(_write(tmp_path, raw), 0.38e-3)
    x10, f10 = fits(10e-3)
    x1, f1 = fits(1e-3)
    np.testing.assert_allclose(x10, [9.64e-3, 10e-3])
    np.testing.assert_allclose(x1, [1e-3, 1e-3])
    np.testing.assert_allclose(f1, 0.1 * f10)
    raw["diameters"]["0.38"]["stage2"]["X1_mm"] = [12.0]  # past the tip at 10 mm
    with pytest.raises(LoadsError, match="off the inserted needle"):
        load_fits(_write(tmp_path, raw), 0.38e-3)(1e-3)


def test_point_loads_validate():
    with pytest.raises(ValueError, match="distances_from_tip_mm"):
        PointLoads((1e-3, 2e-3), (0.0,))
    with pytest.raises(ValueError, match="distances_from_tip_mm"):
        PointLoads((1e-3,), (-1e-3,))
    x, f = PointLoads((1e-3,), (0.02,))(0.015)
    assert x[0] == 0.0  # behind the base: acts where it does no work
    x, f = PointLoads((1e-3, -2e-3), (0.0, 0.004))(0.015)
    np.testing.assert_allclose(x, [0.015, 0.011])  # positions from the base: depth − distance
    np.testing.assert_array_equal(f, [1e-3, -2e-3])


def test_simulate_refuses_extrapolated_fits(tmp_path):
    raw = _broken(lambda b: b.update(depth_range_mm=[0.0, 100.0]))
    fits = load_fits(_write(tmp_path, raw), 0.38e-3)
    tissue, opts = _small_model(depth=0.15, n_elements=4)
    with pytest.raises(LoadsError, match="depth_range_mm"):
        simulate(0.38e-3, 10e-3, tissue, opts, actuation=fits)
