"""TEAM Problem 13: the steel's B-H law, the racetrack coil's field against Biot–Savart, the
section averages, and (slow) a coarse solve against the measurements."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.constants import mu_0

from fem.benchmarks.team13_data import (
    EQ1,
    Team13Steel,
    eq1_flux_density,
    read_air_line,
    read_measured,
)
from fem.benchmarks.team13_geometry import (
    PART_DIRECTION,
    section_flux,
    team13_winding,
)
from fem.materials import load_bh_csv

MM = 1e-3


@pytest.fixture(scope="module")
def steel():
    return Team13Steel.from_csv()


def test_bh_law_reproduces_the_table_and_is_monotone(steel):
    h, b = load_bh_csv(steel_path())
    # every tabulated point but the last (moved onto Eq. 1 by 0.014 %) is reproduced
    assert np.allclose(steel.flux_density(h[:-1]), b[:-1], rtol=1e-12, atol=1e-12)
    assert steel.h_join == pytest.approx(9424.35, abs=0.01)
    assert abs(steel.h_join / h[-1] - 1) < 2e-4
    hh = np.r_[0.0, np.geomspace(1e-3, 1e7, 400_000)]
    B = steel.flux_density(hh)
    assert np.all(np.diff(B) > 0)  # dB/dH > 0: the Jacobian stays SPD
    m, chi, chid = steel.magnetisation(hh)
    assert np.all(chid >= 0) and np.all(chi > 0)
    assert np.all(np.diff(m) >= -1e-9 * m.max())  # M(H) monotone too


def test_bh_law_joins_eq1_continuously(steel):
    a, bb, c = EQ1
    for hj in (steel.h_join, steel.h_peak):
        eps = 1e-10 * hj
        lo, hi = steel.flux_density(np.array([hj - eps, hj + eps]))
        assert abs(hi - lo) < 1e-10  # continuous value (a step would be >= 1e-4 T)
        _, _, d = steel.magnetisation(np.array([hj - eps, hj + eps]))
        assert abs(d[1] - d[0]) <= 1e-4 * max(abs(d[0]), 1.0)  # continuous slope
    # at the first join B is the table's 1.8 T and Eq. (1)'s
    assert steel.flux_density(np.array([steel.h_join]))[0] == pytest.approx(1.8, abs=1e-12)


def test_bh_law_eq1_values(steel):
    a, bb, c = EQ1
    h = np.array([1.2e4, 2e4, 3e4, 4.5e4])
    expect = mu_0 * h + a * h**2 + bb * h + c
    assert np.allclose(steel.flux_density(h), expect, rtol=1e-12)
    assert np.allclose(eq1_flux_density(h), expect, rtol=1e-12)
    # the parabola's peak: Js = 2.158 56 T at 48 866 A/m, B = 2.22 T there (as printed)
    assert steel.js == pytest.approx(2.158556, abs=1e-6)
    assert steel.h_peak == pytest.approx(48866.0, abs=1.0)
    assert steel.flux_density(np.array([steel.h_peak]))[0] == pytest.approx(2.22, abs=5e-4)
    # beyond it B = mu0 H + Js
    h = np.array([6e4, 2e5, 1e6])
    assert np.allclose(steel.flux_density(h), mu_0 * h + steel.js, rtol=1e-12)


def test_bh_law_refuses_a_table_eq1_cannot_continue():
    h, b = load_bh_csv(steel_path())
    with pytest.raises(ValueError, match="team13 steel"):
        Team13Steel(h, b * 1.3)  # Eq. (1) peaks at 2.22 T: it never reaches 2.34 T


def steel_path():
    from fem.benchmarks.team13_data import BH_CURVE

    return BH_CURVE


def test_published_tables_are_complete():
    rows = read_measured()
    assert [r["position"] for r in rows] == list(range(1, 26))
    assert [r["part"] for r in rows] == ["plate"] * 7 + ["flange"] * 11 + ["web"] * 7
    for r in rows:  # the two specimens differ by a few per cent at most
        assert abs(r["measured_G052_T"] / r["measured_G047_T"] - 1) < 0.035
    air = read_air_line()
    assert [r["x_mm"] for r in air] == [10.0 * k for k in range(1, 12)]


def _segment_H(p, a, b, current):
    """Biot–Savart closed form: H (A/m) at points p (n, 3) of a straight filament a -> b."""
    e = (b - a) / np.linalg.norm(b - a)
    ra, rb = p - a, p - b
    c = np.cross(e, ra)
    cos_a = ra @ e / np.linalg.norm(ra, axis=1)
    cos_b = rb @ e / np.linalg.norm(rb, axis=1)
    c2 = np.einsum("ij,ij->i", c, c)
    return current / (4 * np.pi) * c * ((cos_a - cos_b) / c2)[:, None]


def _arc_H(p, centre, radius, t0, t1, current, n=48):
    """Biot–Savart of a circular filament arc (angles t0 -> t1, anticlockwise) at points p,
    by n-point Gauss–Legendre in the angle (the points are far from the arc: converged)."""
    x, w = np.polynomial.legendre.leggauss(n)
    t = 0.5 * (t1 - t0) * (x + 1) + t0
    r = centre + radius * np.c_[np.cos(t), np.sin(t), 0 * t]  # (n, 3)
    dl = radius * np.c_[-np.sin(t), np.cos(t), 0 * t] * (0.5 * (t1 - t0) * w)[:, None]
    d = p[:, None, :] - r[None]  # (m, n, 3)
    return current / (4 * np.pi) * np.sum(
        np.cross(dl[None], d) / np.linalg.norm(d, axis=2)[..., None] ** 3, axis=1
    )


def _racetrack_filament_H(p, half, radius, z, current):
    """A racetrack filament in the plane z: straight sides of half-length ``half − radius``
    and quarter arcs of ``radius`` centred at (±(half − radius), ±(half − radius))."""
    k = half - radius
    H = np.zeros_like(p)
    for cx, cy, t0 in [(k, k, 0.0), (-k, k, np.pi / 2), (-k, -k, np.pi), (k, -k, 1.5 * np.pi)]:
        H += _arc_H(p, np.array([cx, cy, z]), radius, t0, t0 + np.pi / 2, current)
    sides = [((half, -k), (half, k)), ((k, half), (-k, half)),
             ((-half, k), (-half, -k)), ((-k, -half), (k, -half))]
    for (x0, y0), (x1, y1) in sides:
        H += _segment_H(p, np.array([x0, y0, z]), np.array([x1, y1, z]), current)
    return H


def test_racetrack_coil_matches_biot_savart():
    """TEAM 13's coil as current sheets (straight sides exact, arcs faceted) against the
    Biot–Savart integral of filament racetracks over its cross-section (straight sides in
    closed form, true arcs by quadrature; Gauss–Legendre across the wall and the height),
    at points where the steel is."""
    w = team13_winding(1000.0)
    t = w.thickness
    xr, wr = np.polynomial.legendre.leggauss(6)
    xz, wz = np.polynomial.legendre.leggauss(16)
    pts = np.array([[1.6, 0.0, 30.0], [2.1, 20.0, 61.0], [60.0, 40.0, 62.0],
                    [123.0, 40.0, 30.0], [0.0, 0.0, 0.0], [-80.0, -50.0, 63.2]]) * MM
    got = w.field_H(pts, layers=32, corner_segments=48)
    ref = np.zeros_like(pts)
    for a, wa in zip(xr, wr, strict=True):
        d = 0.5 * t * (a + 1)
        for zz, wzz in zip(xz, wz, strict=True):
            ref += 0.25 * wa * wzz * _racetrack_filament_H(
                pts, 75 * MM + d, 25 * MM + d, 0.5 * w.height * zz, w.ampere_turns
            )
    err = np.linalg.norm(got - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert np.all(err < 2e-4), err  # measured: 5e-6 to 7e-5
    # the defaults the solve uses (16 sheets, 12 chords per corner): within 0.1 %
    dflt = w.field_H(pts)
    assert np.all(np.linalg.norm(dflt - ref, axis=1) < 1.5e-3 * np.linalg.norm(ref, axis=1))
    # the centre: H along +z for positive ampere-turns (right-hand rule)
    assert got[4, 2] > 0 and abs(got[4, 0]) < 1e-9 * got[4, 2]


def test_thin_round_coil_matches_the_loop_closed_form():
    """The winding with a round outline (inner radius half its side), thin in wall and
    height: H on the axis -> I R² / (2 (R² + z²)^{3/2})."""
    from fem.sources.coils import Winding

    R, t = 50 * MM, 0.02 * MM
    w = Winding((2 * R, 2 * R), (2 * R + 2 * t, 2 * R + 2 * t), R, R + t, 0.02 * MM, 1.0)
    z = np.array([0.0, 20.0, 63.2, 150.0]) * MM
    got = w.field_H(np.c_[0 * z, 0 * z, z], layers=1, corner_segments=256)[:, 2]
    r = R + 0.5 * t
    ref = r**2 / (2 * (r**2 + z**2) ** 1.5)
    assert np.allclose(got, ref, rtol=2e-4)


@pytest.fixture(scope="module")
def coarse():
    from fem.benchmarks.team13 import team13_mesh

    return team13_mesh(h_gap=1.5 * MM, h_steel=3.2 * MM, h_far=60 * MM)


def test_section_flux_of_uniform_fields_is_exact(coarse):
    """The layer flux of a field uniform in a part is that field's component along the
    part, at any section, including sections on a part's end (the layer is the part's
    own), for the channel and its 180° image."""
    from skfem import Basis, ElementTetP1

    from fem.fields import shape_gradients

    g, mesh = coarse.geometry, coarse.mesh
    G = shape_gradients(Basis(mesh, ElementTetP1(), intorder=1))
    cases = [("plate", (0.0, 20.0, 60.0, 63.2)), ("flange", (2.1, 40.0, 122.1)),
             ("web", (60.0, 30.0, 0.0))]
    for part, coords in cases:
        axis, sign = PART_DIRECTION[part]
        for image in (False, True):
            d = np.zeros(3)
            d[axis] = sign * (-1.0 if image and axis < 2 else 1.0)

            def field(els, pts, d=d):
                return np.tile(0.7 * d, (len(els), 1))

            def skew(els, pts, d=d):  # plus a component across the section's width
                return np.tile(0.7 * d + np.array([0.0, 0.3, 0.0]), (len(els), 1))

            for c in coords:
                got = section_flux(mesh, g, field, part, c * MM, image=image, G=G)
                assert got == pytest.approx(0.7, rel=1e-10), (part, c, image)
                # a component across the width leaks through the layer's side faces: by
                # O(h / width) of it (0.5 % here at the flange's tip, 3.2 mm elements)
                got = section_flux(mesh, g, skew, part, c * MM, image=image, G=G)
                assert got == pytest.approx(0.7, rel=1e-2), (part, c, image)
    with pytest.raises(ValueError, match="outside"):
        section_flux(mesh, g, field, "flange", 1.0 * MM, G=G)


def test_plane_section_flux_and_locate(coarse):
    """The plane-section check: a uniform field along a part gives its component exactly,
    a field varying linearly across the width its mean (the midpoint rule is exact for
    it), and the points are found in elements that hold them; a point outside the mesh
    is refused."""
    from fem.benchmarks.team13_geometry import locate, plane_section_flux

    g, mesh = coarse.geometry, coarse.mesh
    for part, c in (("plate", 30.0), ("flange", 2.1), ("flange", 60.0), ("web", 0.0)):
        axis, sign = PART_DIRECTION[part]
        d = np.zeros(3)
        d[axis] = sign
        y0, y1 = g.part_box(part)[1]

        def field(els, pts, d=d):
            return np.tile(0.7 * d, (len(els), 1))

        def ramp(els, pts, d=d, y0=y0, y1=y1):  # 0.2 T to 1.2 T across the width
            return (0.2 + (pts[:, 1:2] - y0) / (y1 - y0)) * d

        assert plane_section_flux(mesh, g, field, part, c * MM) == pytest.approx(0.7, rel=1e-12)
        assert plane_section_flux(mesh, g, ramp, part, c * MM) == pytest.approx(0.7, rel=1e-9)
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.2, -0.2, 0.0], [0.2, 0.2, 0.2], size=(500, 3))
    els = locate(mesh, pts)
    X = mesh.mapping().invF(pts.T[:, :, None], tind=els)[:, :, 0]
    assert np.all(X >= -1e-9) and np.all(X.sum(axis=0) <= 1 + 1e-9)
    with pytest.raises(ValueError, match="outside the mesh"):
        locate(mesh, np.array([[0.0, 0.0, -0.01]]))


@pytest.fixture(scope="module")
def coarse_p1(coarse):
    """The P1 solve on the coarse mesh at 1000 and 3000 AT, shared by the two tests below
    (the 1000 AT solve starts from zero either way, so it is the one the P2 test compares
    with)."""
    from fem.benchmarks.team13 import team13_solve

    return team13_solve(coarse, read_measured(), ampere_turns=(1000, 3000))


@pytest.mark.slow
def test_team13_coarse_solve(coarse_p1):
    """A coarse solve (1.5 mm in the gaps, 3.2 mm in the steel, about 10^4 nodes): Newton
    converges at both excitations; the flux is conserved along the channel (the flange's
    end, the web's top and foot carry the flange's flux to 3 %); the image channel agrees
    to 1 %; and at 1000 AT the sections 1, 12, 25 sit within 25 % of the measurements
    (this mesh overestimates the flux: the scalar potential's P1 solution is too permeable
    on a coarse gap; docs/fem-verification.md has the mesh study)."""
    rows = read_measured()
    res = coarse_p1
    for r in res:
        assert r.residuals[-1] < 1e-8
        s = r.sections
        for k in (18, 19, 25):
            assert s[k] == pytest.approx(s[17], rel=0.03), (r.ampere_turns, k, s[k], s[17])
        for k in s:
            if k not in (7, 8):
                assert r.mirror_sections[k] == pytest.approx(s[k], rel=0.01)
    r1000 = res[0]
    for row in rows:
        if row["position"] in (1, 12, 25):
            m = 0.5 * (row["measured_G052_T"] + row["measured_G047_T"])
            assert r1000.sections[row["position"]] == pytest.approx(m, rel=0.25)
    assert res[1].sections[1] > r1000.sections[1]  # more ampere-turns, more flux
    assert all(v > 0 for v in r1000.air_line.values())


@pytest.mark.slow
def test_team13_coarse_solve_p2(coarse, coarse_p1):
    """P2 (order = 2) on the coarse mesh at 1000 AT: the flux is conserved along the channel
    (the layer integral at the iron's quadrature, 3 %), the image channel agrees to 1 %, and
    the plate's flux at z = 0 is below P1's on the same mesh (the P2 space contains the P1
    one: the scalar potential's surplus of flux, which P1 shows on every mesh of the study,
    shrinks) while staying above the measurement."""
    from fem.benchmarks.team13 import team13_solve

    rows = read_measured()
    p1 = coarse_p1[0]
    assert p1.ampere_turns == 1000
    p2 = team13_solve(coarse, rows, ampere_turns=(1000,), order=2)[0]
    assert p2.residuals[-1] < 1e-8
    s = p2.sections
    for k in (18, 19, 25):
        assert s[k] == pytest.approx(s[17], rel=0.03), (k, s[k], s[17])
    for k in s:
        if k not in (7, 8):
            assert p2.mirror_sections[k] == pytest.approx(s[k], rel=0.01)
    m1 = next(0.5 * (r["measured_G052_T"] + r["measured_G047_T"]) for r in rows
              if r["position"] == 1)
    assert m1 < s[1] < p1.sections[1]


def test_docs_quote_the_shipped_mesh_studies():
    """docs/fem-verification.md's TEAM 13 study table is the shipped study CSV as
    scripts/team13_mesh_study.py renders it, and its Richardson estimates are recomputed
    from that CSV (so the quoted numbers cannot drift from the data)."""
    import importlib.util
    from pathlib import Path

    from fem.benchmarks.convergence import richardson

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "team13_mesh_study", root / "scripts" / "team13_mesh_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    csv_path = root / "docs" / "data" / "team13_mesh_study.csv"
    doc = (root / "docs" / "fem-verification.md").read_text()
    assert mod.markdown(csv_path) in doc
    import csv

    with open(csv_path) as fh:
        study = list(csv.DictReader(fh))
    rows = sorted((r for r in study if r["h_steel_mm"] == "1.6" and r["order"] == "1"
                   and r["gap_margin_mm"] == "1.0" and float(r["ampere_turns"]) == 1000),
                  key=lambda r: float(r["h_gap_mm"]))
    h = [float(r["h_gap_mm"]) for r in rows]
    # the docs say the P1 gap series shows no observed order; the first-order extrapolation
    # of the two finest meshes they quote is recomputed here
    for key in ("B1_T", "mean_error_pct"):
        assert richardson(h, [float(r[key]) for r in rows]) is None
    f = {k: [float(r[k]) for r in rows[:2]] for k in ("B1_T", "mean_error_pct")}
    lim = {k: v[0] - (v[1] - v[0]) * h[0] / (h[1] - h[0]) for k, v in f.items()}
    assert "no monotone convergence" in doc
    assert f"mean error of {lim['mean_error_pct']:.1f} % and B1 = {lim['B1_T']:.3f} T" in doc
    # the P2 family (every size scaled together): its observed order and Richardson limits
    fam = [v for k, v in mod.series(study).items() if k[0] == "family" and k[1] == "2"]
    assert len(fam) == 1
    sel = fam[0][:3]
    h = [float(r["h_gap_mm"]) for r in sel]
    for key, fmt in (("mean_error_pct", "{:.2f} %"), ("B1_T", "{:.3f} T")):
        est = richardson(h, [float(r[key]) for r in sel])
        if est is None:
            assert f"{key}: no monotone convergence" in doc
        else:
            assert f"{key}: observed order {est[0]:.2f}, limit {fmt.format(est[1])}" in doc


def test_team20_readings_mean_and_spread_as_documented():
    """The TEAM 20 measured force by source: the docs' mean and spread rows are these
    readings' (docs/fem-verification.md, TEAM 20)."""
    import csv
    from pathlib import Path

    from fem.benchmarks.team20 import MEASURED_FORCE_N
    from fem.materials import DATA_DIR

    doc = (Path(__file__).resolve().parents[1] / "docs" / "fem-verification.md").read_text()
    ats = (1000, 3000, 4500, 5000)
    with open(DATA_DIR / "team20_force_readings.csv") as fh:
        rows = list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))
    vals = np.array([[float(r[f"AT{a}_N"]) for a in ats] for r in rows])
    assert list(vals[0]) == [MEASURED_FORCE_N[a] for a in ats]  # the default is the first
    mean = vals.mean(axis=0)
    spread = 100 * (vals.max(axis=0) - vals.min(axis=0)) / mean
    assert "| mean of the three | " + " | ".join(f"{m:.2f}" for m in mean) + " |" in doc
    assert ("| spread (max − min) / mean | " + " | ".join(f"{s:.1f} %" for s in spread)
            + " |") in doc


def test_docs_quote_the_team20_p2_study():
    """docs/fem-verification.md's TEAM 20 P2 table is the shipped study CSV as
    scripts/team20_mesh_study.py renders it (errors against the readings' mean)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "team20_mesh_study", root / "scripts" / "team20_mesh_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    doc = (root / "docs" / "fem-verification.md").read_text()
    assert mod.markdown(root / "docs" / "data" / "team20_mesh_study_p2.csv") in doc


def test_docs_quote_team20_box_and_gap_rows():
    """The TEAM 20 far-box and gap-size rows (1000 AT): the changes the docs quote, against
    the default P2 mesh's force, and the claim that the gap's refinement has levelled off."""
    import csv
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    with open(root / "docs" / "data" / "team20_mesh_study_p2.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if float(r["ampere_turns"]) == 1000
                and r["order"] == "2" and float(r["scale"]) == 1.0]
    f = {(float(r["h_gap_mm"]), float(r["box_scale"])): float(r["force_eggshell_N"])
         for r in rows}
    doc = " ".join((root / "docs" / "fem-verification.md").read_text().split())
    ref = f[(0.5, 1.0)]

    def pct(v):
        return 100 * (v / ref - 1)

    assert (f"moves the force by {pct(f[(0.5, 1.5)]):+.2f} % and "
            f"{pct(f[(0.5, 2.0)]):+.2f} %").replace("-", "−") in doc
    assert f"lowers it by {-pct(f[(0.35, 1.0)]):.2f} % and {-pct(f[(0.25, 1.0)]):.2f} %" in doc
    assert abs(f[(0.25, 1.0)] / f[(0.35, 1.0)] - 1) < 5e-4  # "no longer moves"
    assert f"to {f[(0.25, 1.0)]:.3f} N" in doc


def test_normal_plane_refuses_a_field_along_the_plane(coarse):
    """u = 0 on a plane holds only where the sources' field is normal to it: a uniform
    field along x lies in z = 0, its potential varies there, and the problem is refused;
    along z it is accepted (the pinned phi_s then vanishes on the plane)."""
    from fem.iron.magnetostatics import build_iron_problem
    from fem.sources.coils import UniformField

    mats = {k: Team13Steel.from_csv() for k in ("plate", "flange", "corner", "web")}
    with pytest.raises(ValueError, match="not single-valued"):
        build_iron_problem(coarse.mesh, UniformField((1e3, 0.0, 0.0)), mats,
                           normal_plane="mirror")
    prob = build_iron_problem(coarse.mesh, UniformField((0.0, 0.0, 1e3)), mats,
                              normal_plane="mirror")
    plane = np.unique(coarse.mesh.facets[:, coarse.mesh.boundaries["mirror"]])
    assert np.allclose(prob.phi_s_nodes[plane], 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="normal_plane"):
        build_iron_problem(coarse.mesh, UniformField((0.0, 0.0, 1e3)), mats,
                           normal_plane="nowhere")


def test_docs_quote_the_saved_air_line():
    """docs/fem-verification.md's Table 2 comparison is the saved 3000 AT run against the
    shipped Hall-probe line, as scripts/team13_mesh_study.py renders it."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "team13_mesh_study", root / "scripts" / "team13_mesh_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    table, mean = mod.air_line_markdown(root / "docs" / "data" / "team13_run_h035.json",
                                        root / "fem" / "data" / "team13_air_line.csv")
    doc = (root / "docs" / "fem-verification.md").read_text()
    assert table in doc and f"a mean of {mean:+.1f} %" in doc
    import json

    rec = json.loads((root / "docs" / "data" / "team13_run_h035.json").read_text())
    r1, r3 = rec["results"]
    assert (f"{r1['newton']} and {r3['newton']} Newton steps, {r1['cpu']:.0f} and "
            f"{r3['cpu']:.0f} CPU s") in doc
    assert f"carries {r3['sections']['1']:.3f} T at z = 0" in doc
