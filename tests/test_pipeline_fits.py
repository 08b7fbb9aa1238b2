"""Polynomial fits of the point loads, and the fits file round trip."""

import json

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from pipeline.fits import (
    LOADS_COLUMNS,
    LoadFitOptions,
    evaluate,
    fit_diameter,
    fit_polynomial,
    fits_document,
    loads_rows,
    read_fits,
    read_loads_table,
)
from pipeline.io import write_csv, write_json
from pipeline.reduce import StageLoads


def test_fit_recovers_cubic():
    c = [0.3, 0.12, -1.5e-3, 4e-6]
    x = np.linspace(10, 150, 15)
    coef, rms, deg = fit_polynomial(x, Polynomial(c)(x), 3)
    assert deg == 3
    assert np.allclose(coef, c, rtol=1e-8, atol=1e-12)
    assert rms < 1e-10


def test_fit_lowers_degree_with_few_points():
    coef, _, deg = fit_polynomial([90.0, 100.0], [2.0, 3.0], 3)
    assert deg == 1
    assert coef == pytest.approx([-7.0, 0.1])


def synthetic_loads():
    f = Polynomial([0.0, 0.2, -2e-3, 5e-6])
    f1, f2, x1 = (
        Polynomial([3.0, 0.01, 0, 0]),
        Polynomial([-2.0, -0.05, 1e-4, 0]),
        Polynomial([10.0, 0.6]),
    )
    out = []
    for d in range(10, 151, 10):
        if d < 90:
            out.append(StageLoads(depth=d * 1e-3, stage=1, moment=0.0, F=f(d) * 1e-3))
        else:
            out.append(
                StageLoads(
                    depth=d * 1e-3,
                    stage=2,
                    moment=0.0,
                    F1=f1(d) * 1e-3,
                    X1=x1(d) * 1e-3,
                    F2=f2(d) * 1e-3,
                )
            )
    return out, (f, f1, f2, x1)


def test_fits_round_trip(tmp_path):
    loads, (f, f1, f2, x1) = synthetic_loads()
    csv_path = tmp_path / "d0.38.csv"
    write_csv(csv_path, LOADS_COLUMNS, loads_rows(loads))
    rows = read_loads_table(csv_path, [pl.depth for pl in loads])
    entry = fit_diameter(rows, 0.38, LoadFitOptions())
    assert entry["switch_depth_mm"] == 90.0
    assert entry["depth_range_mm"] == [0.0, 150.0]
    path = tmp_path / "fits.json"
    write_json(path, fits_document([entry]))
    doc = read_fits(path)
    back = doc["diameters"]["0.38"]
    assert back == json.loads(json.dumps(entry))
    d = np.array([20.0, 50.0, 95.0, 140.0])
    got = evaluate(back, d)
    # CSV keeps 6 significant digits: the fits reproduce the polynomials to that precision.
    assert np.allclose(got["F_mN"][:2], f(d[:2]), rtol=1e-4)
    assert np.allclose(got["F1_mN"][2:], f1(d[2:]), rtol=1e-4)
    assert np.allclose(got["F2_mN"][2:], f2(d[2:]), rtol=1e-4)
    assert np.allclose(got["X1_mm"][2:], x1(d[2:]), rtol=1e-4)
    assert np.all(np.isnan(got["F_mN"][2:]))


def test_read_fits_rejects_other_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"diameters": {}}')
    with pytest.raises(ValueError, match="not a fits file"):
        read_fits(p)
