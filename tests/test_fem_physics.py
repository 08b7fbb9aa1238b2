"""Physics checks of the FE solver on coarse meshes: closed forms, limits, independent estimates.

Each mesh takes a second or two; the whole file runs in well under a minute.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.constants import mu_0

from fem import FemSettings, Magnet, NeedleArc, NeedlePolyline, arc_radius, load_mesh, mesh_geometry
from fem.fields import eggshell_forces, mutual_eggshell_forces, p1_gradient
from fem.loads import kelvin_element_loads
from fem.materials import LinearMaterial
from fem.meshing import bodies_in_air, box_planes, gmsh_session
from fem.newton import NewtonError
from fem.sources.magnets import magnet_source
from fem.volume.assembly import build_problem, element_fields
from fem.volume.magnetostatics import solve
from fem.volume.sweep import NeedleStudy

pytestmark = pytest.mark.slow


PAPER_MAGNET = Magnet(
    type="cuboid",
    dimensions=(0.1016, 0.0254, 0.0508),
    centre=(0.0708, 0.0267, 0.0),
    magnetisation=(0.0, 1.0, 0.0),
    remanence=1.32,
    coercivity=935e3,
)
# The default resolution at the needle (4 elements across), on a shorter needle.


def sphere_mesh(
    path, radius, centre, half_box, h_in, h_out, magnet: Magnet | None = None, thickness=4.0
):
    """Sphere (group ``needle_0``) in an air box, optionally with a cuboid ``magnet_0``."""
    with gmsh_session("sphere", threads=1) as gmsh:
        occ = gmsh.model.occ
        bodies = {"needle_0": [(3, occ.addSphere(*centre, radius))]}
        if magnet is not None:
            lo, hi = magnet.bounding_box()
            bodies["magnet_0"] = [(3, occ.addBox(*lo, *(hi - lo)))]
        box = occ.addBox(-half_box, -half_box, -half_box, 2 * half_box, 2 * half_box, 2 * half_box)
        lo = np.full(3, -half_box)
        bodies_in_air(gmsh, (3, box), bodies, planes=box_planes(lo, -lo), expect_outer=6)
        f = gmsh.model.mesh.field
        ball = f.add("Ball")
        f.setNumber(ball, "Radius", 1.2 * radius)
        f.setNumber(ball, "Thickness", thickness * radius)
        f.setNumber(ball, "VIn", h_in)
        f.setNumber(ball, "VOut", h_out)
        for k, v in zip(("XCenter", "YCenter", "ZCenter"), centre, strict=True):
            f.setNumber(ball, k, v)
        f.setAsBackgroundMesh(ball)
        for k, v in (
            ("Mesh.MeshSizeFromPoints", 0),
            ("Mesh.MeshSizeFromCurvature", 0),
            ("Mesh.MeshSizeExtendFromBoundary", 0),
            ("Mesh.RandomSeed", 1),
            ("Mesh.Algorithm3D", 1),
        ):
            gmsh.option.setNumber(k, v)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))


def test_linear_sphere_in_uniform_field(tmp_path):
    """Interior field of a sphere of μr in a uniform applied field: 3/(μr+2) of the applied."""
    a, mur, H0 = 5e-3, 50.0, 1e4
    path = tmp_path / "sphere.msh"
    sphere_mesh(path, a, (0.0, 0.0, 0.0), 0.08, 0.5e-3, 12e-3, thickness=12.0)
    mesh = load_mesh(path, 0, 1)
    # Applied field along x: phi = -H0 x on the box (its dipole correction there is < 0.1 %).
    x = mesh.p[0]
    r = np.linalg.norm(mesh.p, axis=0)
    k = (mur - 1) / (mur + 2)
    phi_exact_out = -H0 * x * (1 - k * a**3 / np.maximum(r, a) ** 3)
    prob = build_problem(mesh, (), dirichlet=phi_exact_out)
    el = mesh.groups["needle_0"]
    sol = solve(prob, el, LinearMaterial(mur), rtol=1e-8)
    H = element_fields(prob, sol.phi, el)
    vol = prob.vol[el]
    H_mean = (H * vol[:, None]).sum(axis=0) / vol.sum()
    expected = 3 / (mur + 2) * H0
    assert H_mean[0] == pytest.approx(expected, rel=0.02)
    assert np.hypot(H_mean[1], H_mean[2]) < 0.01 * expected


SMALL_MAGNET = Magnet(
    type="cuboid",
    dimensions=(0.02, 0.01, 0.02),
    centre=(0.0, 0.015, 0.0),
    magnetisation=(0.0, 1.0, 0.0),
    remanence=1.2,
    recoil_permeability=1.0,
)


def test_force_on_small_sphere_matches_dipole_formula(tmp_path):
    """F = 2π a³ μ0 (μr−1)/(μr+2) ∇|H|² for a small linear sphere in the magnet's gradient."""
    a, mur = 1e-3, 20.0
    c = np.array([0.006, 0.0, 0.0])  # 10 mm below the face, off-centre: gradient in x and y
    path = tmp_path / "sphere_magnet.msh"
    sphere_mesh(path, a, tuple(c), 0.06, 0.12e-3, 6e-3, SMALL_MAGNET, thickness=12.0)
    mesh = load_mesh(path, 1, 1)
    src = magnet_source((SMALL_MAGNET,))
    prob = build_problem(mesh, (SMALL_MAGNET,), "robin", reduced=True)
    el = mesh.groups["needle_0"]
    xc = mesh.p[:, mesh.t[:, el]].mean(axis=1).T
    H_s, grad = src.field_and_gradient(xc)
    prob.h_source[el] = H_s
    sol = solve(prob, el, LinearMaterial(mur), rtol=1e-8)
    F_kelvin = kelvin_element_loads(sol.M, prob.vol[el], H_s, grad)[0].sum(axis=0)

    # Dipole formula with the closed-form field.
    h = 1e-5
    H2 = [
        np.sum(src.field_H(np.array([c + s * h * e]))[0] ** 2) for e in np.eye(3) for s in (1, -1)
    ]
    grad_H2 = np.array([(H2[2 * j] - H2[2 * j + 1]) / (2 * h) for j in range(3)])
    F_dip = 2 * np.pi * a**3 * mu_0 * (mur - 1) / (mur + 2) * grad_H2
    assert np.linalg.norm(F_kelvin - F_dip) < 0.05 * np.linalg.norm(F_dip)

    # Eggshell on the FE field: independent of the closed-form gradient.
    g = np.clip(1 - (np.linalg.norm(mesh.p.T - c, axis=1) - a) / (2 * a), 0, 1)
    gt = g[mesh.t]
    not_air = np.zeros(mesh.t.shape[1], bool)
    not_air[el] = True
    not_air[mesh.groups["magnet_0"]] = True
    shell = np.flatnonzero((gt.max(axis=0) > 0) & (gt.min(axis=0) < 1) & ~not_air)
    xs = mesh.p[:, mesh.t[:, shell]].mean(axis=1).T
    H_shell = element_fields(prob, sol.phi, shell) + src.field_H(xs)
    grad_g = p1_gradient(prob.G, mesh.t, g, shell)
    F_egg = eggshell_forces(mu_0 * H_shell, grad_g, prob.vol[shell]).sum(axis=0)
    assert np.linalg.norm(F_egg - F_dip) < 0.05 * np.linalg.norm(F_dip)
    # The mutual stress alone (the sphere's force on itself left out), as the sweep takes it.
    H_r = element_fields(prob, sol.phi, shell)
    F_mut = mutual_eggshell_forces(mu_0 * src.field_H(xs), mu_0 * H_r, grad_g,
                                   prob.vol[shell]).sum(axis=0)
    print("sphere: |F - F_dip| / |F_dip|: Kelvin", np.linalg.norm(F_kelvin - F_dip)
          / np.linalg.norm(F_dip), "eggshell", np.linalg.norm(F_egg - F_dip)
          / np.linalg.norm(F_dip), "mutual", np.linalg.norm(F_mut - F_dip)
          / np.linalg.norm(F_dip))
    assert np.linalg.norm(F_mut - F_dip) < 0.05 * np.linalg.norm(F_dip)


COARSE = FemSettings(needle_cells_across=4.0, size_growth=0.5, size_magnet=6e-3, size_far=15e-3)
# For the magnet's field: finer in and near the magnet, the needle as air.
FIELD = FemSettings(needle_cells_across=2.0, size_growth=0.3, size_magnet=3e-3, size_far=15e-3)


@pytest.fixture(scope="module")
def coarse_paper(tmp_path_factory):
    """The paper's set-up, 0.38 mm needle cut at 30/60/90 mm, on a coarse mesh (~2 s)."""
    nd = NeedleArc(3.8e-4, arc_radius(0.15, 0.0275), -1, (0.03, 0.06, 0.09))
    path = tmp_path_factory.mktemp("fem") / "coarse.msh"
    info = mesh_geometry((PAPER_MAGNET,), nd, COARSE, path)
    return nd, path, info


def test_mesh_groups_sizes_and_faceting(coarse_paper):
    nd, path, info = coarse_paper
    mesh = load_mesh(path, 1, 3)
    assert set(mesh.groups) == {"magnet_0", "needle_0", "needle_1", "needle_2", "air"}
    prob = build_problem(mesh, (PAPER_MAGNET,))
    # The meshed needle loses volume to faceting (inscribed facets); the study corrects it.
    vol = [prob.vol[mesh.groups[f"needle_{k}"]].sum() for k in range(3)]
    exact = np.pi * nd.diameter**2 / 4 * 0.03
    assert all(0.8 < v / exact < 1.0 for v in vol)
    # At least 4 elements across the diameter.
    assert info["h_needle_m"] <= nd.diameter / 4


def test_mesh_is_repeatable(tmp_path):
    """Pinned options: the same inputs give the same mesh, node for node."""
    import meshio

    nd = NeedleArc(3.8e-4, arc_radius(0.15, 0.0275), -1, (0.02,))
    coarse = FemSettings(
        needle_cells_across=1.5, size_growth=1.0, size_magnet=10e-3, size_far=20e-3
    )
    a, b = tmp_path / "a.msh", tmp_path / "b.msh"
    mesh_geometry((PAPER_MAGNET,), nd, coarse, a)
    mesh_geometry((PAPER_MAGNET,), nd, coarse, b)
    ma, mb = meshio.read(a), meshio.read(b)
    assert np.array_equal(ma.points, mb.points)
    assert all(np.array_equal(x.data, y.data) for x, y in zip(ma.cells, mb.cells, strict=True))


def _needle_edges(path, nd, n_magnets=1):
    """Longest edge (m) of each needle element and its centroid's distance (m) to the tip."""
    mesh = load_mesh(path, n_magnets, len(nd.cuts))
    el = np.concatenate([mesh.groups[f"needle_{k}"] for k in range(len(nd.cuts))])
    p, t = mesh.p, mesh.t[:, el]
    pairs = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
    h = np.max([np.linalg.norm(p[:, t[a]] - p[:, t[b]], axis=0) for a, b in pairs], axis=0)
    u = np.linalg.norm(p[:, t].mean(axis=1).T - nd.points([nd.cuts[-1]])[0], axis=1)
    return h, u


def test_tip_refinement_is_local(tmp_path):
    """tip_cells_across refines the needle within tip_zone of the deepest cut's tip only."""
    nd = NeedleArc(3.8e-4, arc_radius(0.15, 0.0275), -1, (0.01, 0.02))
    coarse = FemSettings(
        needle_cells_across=2.0, size_growth=1.0, size_magnet=10e-3, size_far=20e-3
    )
    tip = dataclasses.replace(coarse, tip_cells_across=4.0, tip_zone=0.5e-3)
    (h0, u0), (h1, u1) = (
        _needle_edges(_mesh(tmp_path / f"{i}.msh", nd, fem), nd)
        for i, fem in enumerate((coarse, tip))
    )
    near0, near1 = h0[u0 < 0.5e-3].mean(), h1[u1 < 0.5e-3].mean()
    assert near1 < 0.6 * near0  # 0.15 against 0.33 mm
    assert h1.min() >= 0.5 * nd.diameter / 4 - 1e-12  # Mesh.MeshSizeMin lets the tip size through
    far0, far1 = u0 > 4e-3, u1 > 4e-3  # beyond the zone and its transition
    assert h1[far1].mean() == pytest.approx(h0[far0].mean(), rel=0.05)
    assert far1.sum() == pytest.approx(far0.sum(), rel=0.05)


def _mesh(path, nd, fem):
    mesh_geometry((PAPER_MAGNET,), nd, fem, path)
    return path


# A cylinder magnet of about the paper block's volume, its axis along the magnetisation,
# its near face 14.2 mm from the needle line like the block's.
CYLINDER = Magnet(
    type="cylinder",
    dimensions=(0.06, 0.025),
    centre=(0.0708, 0.0267, 0.0),
    magnetisation=(0.0, 1.0, 0.0),
    remanence=1.32,
    coercivity=935e3,
    axis="y",
)


# Worst 1 mm slice errors measured: cuboid μrec = 1 1.94 %, cuboid μrec 1.59 %, cylinder
# 2.60 % (2.43 % for the cylinder with μrec = 1, where the closed form is exact: the FE's
# own error on the faceted round magnet, largest at the far end of the line).
FIELD_TOL = {("cuboid", 1.0): 0.02, ("cuboid", PAPER_MAGNET.mu_rec): 0.02, ("cylinder", None): 0.03}


@pytest.fixture(scope="module")
def field_mesh(tmp_path_factory):
    """The FIELD mesh of a magnet and the needle line, made once per magnet geometry (the two
    cuboid cases differ only in μrec, which the mesh does not see; 5 s a mesh)."""
    made = {}

    def mesh_for(magnet, nd):
        key = (magnet.type, magnet.dimensions, magnet.centre, magnet.magnetisation, magnet.axis)
        if key not in made:
            path = tmp_path_factory.mktemp("field") / "field.msh"
            mesh_geometry((magnet,), nd, FIELD, path)
            made[key] = path
        return made[key]

    return mesh_for


@pytest.mark.parametrize(
    ("shape", "mu_rec"), [("cuboid", 1.0), ("cuboid", PAPER_MAGNET.mu_rec), ("cylinder", None)]
)
def test_magnet_field_matches_closed_form(field_mesh, shape, mu_rec):
    """Total-potential FE field of the magnet against the closed form along the needle:
    magpylib itself for μrec = 1, the self-consistent cell model for the paper's μrec (the
    cuboid's cells, or the cylinder's rings x slices)."""
    nd = NeedleArc(3.8e-4, arc_radius(0.15, 0.0275), -1, (0.03, 0.06, 0.09))
    if shape == "cylinder":
        magnet = CYLINDER
    else:
        magnet = Magnet(
            **{**PAPER_MAGNET.__dict__, "coercivity": None, "recoil_permeability": mu_rec}
        )
    mesh = load_mesh(field_mesh(magnet, nd), 1, 3)
    prob = build_problem(mesh, (magnet,), "robin")
    sol = solve(prob, np.zeros(0, dtype=int), LinearMaterial(1.0))
    el = prob.steel_elements
    xc = mesh.p[:, mesh.t[:, el]].mean(axis=1).T
    H_fe = element_fields(prob, sol.phi, el)
    H_ref = magnet_source((magnet,)).field_H(xc)
    # Points >= 2 mm from the magnet (all of the needle line, 14 mm off), in 1 mm slices.
    assert np.min(magnet.distance_to(xc)) > 2e-3
    s = nd.project(xc)
    worst = 0.0
    for lo in np.arange(0.0, 0.09, 1e-3):
        k = (s >= lo) & (s < lo + 1e-3)
        err = np.linalg.norm(H_fe[k].mean(axis=0) - H_ref[k].mean(axis=0))
        worst = max(worst, err / np.linalg.norm(H_ref[k].mean(axis=0)))
    print(f"{shape} mu_rec={magnet.mu_rec:.3f}: worst slice error {worst:.4f}")
    assert worst < FIELD_TOL[shape, mu_rec]


@pytest.fixture(scope="module")
def coarse_study(coarse_paper):
    nd, path, _ = coarse_paper
    study = NeedleStudy(path, (PAPER_MAGNET,), nd, COARSE)
    results = []
    for k in range(3):
        sol = study.solve_cut(k)
        results.append(study.loads(k, sol))
    return study, results


def test_newton_converges_on_default_case(coarse_study, record_property):
    _, results = coarse_study
    its = [r.info["newton_iterations"] for r in results]
    record_property("newton_iterations", its)
    print("Newton iterations at 30/60/90 mm:", its)
    assert all(1 <= i <= 10 for i in its)  # 5, 3, 3 measured (5, 5, 6 without the start patch)
    assert all(r.info["line_search_shortfalls"] == 0 for r in results)
    # Saturating steel: mean |M| near, and below, Js/mu0 = 1.59e6 A/m.
    for r in results:
        assert 0.5e6 < r.info["mean_M_A_per_m"] < 1.6e6


def test_two_load_methods_agree(coarse_study):
    """Kelvin + couple (M in the steel, closed-form field) against the mutual-stress
    eggshell (the FE's reaction field in the air): 3-D resultant and the section moments
    about the cuts on the arc within 1 % (of the largest). Their straight-beam projections
    need not agree (fem.results.DepthResult.from_methods): not asserted."""
    _, results = coarse_study
    for r in results:
        i = r.info
        print(f"{i['depth_mm']:.0f} mm: resultant {i['resultant_diff_rel']:.2e}, arc moments "
              f"{i['max_arc_moment_diff_rel']:.2e}, straight beam {i['max_moment_diff_rel']:.2e}")
        fk = np.array(i["kelvin_force_xyz_N"])
        fe = np.array(i["eggshell_force_xyz_N"])
        assert np.linalg.norm(fk - fe) / np.linalg.norm(fk) == pytest.approx(
            i["resultant_diff_rel"], rel=1e-9)
        assert i["resultant_diff_rel"] < 0.01
        assert i["max_arc_moment_diff_rel"] < 0.01


def test_reduced_and_total_potential_agree(coarse_paper, coarse_study):
    """The two field formulations (closed-form source vs meshed magnet) on the same mesh:
    F within 2 % (0.6 and 1.3 % measured), M0 within 2.5 % (0.6 and 1.5 %)."""
    nd, path, _ = coarse_paper
    _, results = coarse_study
    total = NeedleStudy(path, (PAPER_MAGNET,), nd, dataclasses.replace(COARSE, formulation="total"))
    for k in (0, 2):
        r = total.loads(k, total.solve_cut(k))
        assert r.info["total_force_N"] == pytest.approx(results[k].info["total_force_N"], rel=0.02)
        assert r.info["base_moment_Nm"] == pytest.approx(
            results[k].info["base_moment_Nm"], rel=0.025
        )


def test_start_patch_moves_only_where_newton_starts(coarse_paper, coarse_study):
    """The start patch on each new segment (fem.start_patch_diameters) changes where Newton
    starts, not what it converges to: the loads at 60 and 90 mm agree with a sweep without
    it to within the stopping rule's tolerance (1e-3), in fewer global Newton steps."""
    nd, path, _ = coarse_paper
    _, results = coarse_study
    fem = dataclasses.replace(COARSE, start_patch_diameters=0)
    plain = NeedleStudy(path, (PAPER_MAGNET,), nd, fem)
    its_with, its_without = [], []
    for k in range(3):
        r = plain.loads(k, plain.solve_cut(k))
        if k == 0:
            continue
        assert results[k].info["start_patch_iterations"] > 0
        assert r.info["start_patch_iterations"] == 0
        for key in ("total_force_N", "base_moment_Nm"):
            assert r.info[key] == pytest.approx(results[k].info[key], rel=1e-3)
        its_with.append(results[k].info["newton_iterations"])
        its_without.append(r.info["newton_iterations"])
    print("Newton steps at 60/90 mm with / without the start patch:", its_with, its_without)
    assert sum(its_with) < sum(its_without)


def test_newton_failure_is_an_error(coarse_paper):
    nd, path, _ = coarse_paper
    study = NeedleStudy(path, (PAPER_MAGNET,), nd, dataclasses.replace(COARSE, newton_max_iter=1))
    with pytest.raises(NewtonError, match=r"did not converge in 1 iterations.*depth 90 mm"):
        study.solve_cut(2)


def test_load_sign_and_stages(coarse_study):
    """Pull toward the magnet overall; a pull peak at the tip at 30 mm, a repulsive tip at 90 mm."""
    _, (r30, _, r90) = coarse_study
    for r in (r30, r90):
        assert r.info["total_force_N"] > 0
        s, ds, cols = r.table()
        assert np.sum(cols["q_N_per_m"] * ds) == pytest.approx(r.info["total_force_N"], rel=1e-9)
    # 30 mm: the load peaks at the tip and pulls there (tip bin positive, no repulsion).
    _, _, c30 = r30.table()
    assert r30.tip_point > 0 and c30["q_N_per_m"][-1] > 0
    assert r30.s[np.argmax(r30.q_distributed)] > 0.02
    # 90 mm: a repulsive tip and a pull peak further back (well behind the tip).
    assert r90.tip_point < 0
    assert r90.s[np.argmax(r90.q_distributed)] < 0.07


def test_polyline_centre_line_matches_the_arc(tmp_path):
    """A needle given as a polyline through points of the arc gives the arc's loads."""
    arc = NeedleArc(3.8e-4, arc_radius(0.15, 0.0275), -1, (0.06,))
    poly = NeedlePolyline(3.8e-4, tuple(map(tuple, arc.points(np.linspace(0, 0.06, 31)))), (0.06,))
    x = arc.points([0.01, 0.033, 0.05]) + [0.0, 2e-4, 1e-4]
    assert np.allclose(poly.project(x), arc.project(x), atol=1e-6)
    coarse = FemSettings(
        needle_cells_across=2.0, size_growth=1.0, size_magnet=10e-3, size_far=20e-3
    )
    out = []
    for nd in (arc, poly):
        path = tmp_path / f"{type(nd).__name__}.msh"
        mesh_geometry((PAPER_MAGNET,), nd, coarse, path)
        study = NeedleStudy(path, (PAPER_MAGNET,), nd, coarse)
        out.append(study.loads(0, study.solve_cut(0)).info)
    assert out[1]["total_force_N"] == pytest.approx(out[0]["total_force_N"], rel=0.02)
    assert out[1]["base_moment_Nm"] == pytest.approx(out[0]["base_moment_Nm"], rel=0.02)


class _Saturated:
    """A steel saturated at any field: M = Ms Ĥ (χ = Ms/|H|, χ_d = 0)."""

    Ms = 1.6e6

    def magnetisation(self, h):
        h = np.asarray(h, float)
        return np.full_like(h, self.Ms), self.Ms / h, np.zeros_like(h)


def _disk_potential(x, centre, radius, sigma, n=24):
    """Potential (A) at points x (k, 3) of a disk of charge density sigma (A/m) normal to x."""
    r = radius * np.sqrt((np.arange(n) + 0.5) / n)  # equal-area rings, 2n angles each
    th = 2 * np.pi * (np.arange(2 * n) + 0.5) / (2 * n)
    R, T = np.meshgrid(r, th, indexing="ij")
    q = np.c_[np.zeros(R.size), (R * np.cos(T)).ravel(), (R * np.sin(T)).ravel()] + centre
    d = np.linalg.norm(x[:, None, :] - q[None], axis=2)
    return sigma * np.pi * radius**2 / R.size / (4 * np.pi) * np.sum(1 / d, axis=1)


def test_saturated_rod_is_two_charged_end_faces(tmp_path):
    """A rod with M = Ms everywhere (a saturated steel in an axial field 1000 Ms) carries
    the magnetic charge ±Ms on its end faces only: its potential is that of two charged
    disks. The rod's own field is the FE's reduced potential (Dirichlet data from the
    closed form on the box); the disks have the meshed (faceted) cross-section."""
    L, d = 0.01, 4e-4
    nd = NeedleArc(d, float("inf"), 1, (L,))
    coarse = FemSettings(
        needle_cells_across=3.0, size_growth=0.5, size_magnet=3e-3, size_far=3e-3, air_margin=6e-3
    )
    path = tmp_path / "rod.msh"
    mesh_geometry((), nd, coarse, path)
    mesh = load_mesh(path, 0, 1)
    el = mesh.groups["needle_0"]
    prob0 = build_problem(mesh, ())
    a = np.sqrt(prob0.vol[el].sum() / (np.pi * L))  # 0.97 d/2
    Ms = _Saturated.Ms

    def exact(x):
        return _disk_potential(x, [L, 0, 0], a, Ms) + _disk_potential(x, [0, 0, 0], a, -Ms)

    prob = build_problem(mesh, (), dirichlet=exact(mesh.p.T), reduced=True)
    prob.h_source[el] = [1e3 * Ms, 0.0, 0.0]
    sol = solve(prob, el, _Saturated(), rtol=1e-10)
    assert np.all(sol.M[:, 0] > (1 - 1e-6) * Ms)  # M = Ms along the axis
    x = mesh.p.T
    dist = nd.distance_to_solid(x, L)
    for lo, hi, expect in ((1e-3, 2e-3, 0.88), (2e-3, 4e-3, 0.91)):
        k = (dist > lo) & (dist < hi)
        e = exact(x[k])
        big = np.abs(e) > 0.3 * np.abs(e).max()
        ratio = np.median(sol.phi[k][big] / e[big])
        # Measured 0.88 and 0.91 on this coarse mesh (P1 under-resolves the charges: 0.97
        # and 0.99 at twice the resolution). A scale error (μ0, 2, 4π) is far outside.
        assert ratio == pytest.approx(expect, abs=0.03), (lo, ratio)


def test_pinned_load_against_pole_estimate(coarse_study):
    """The coarse FE force at 30 mm against an estimate derived without the FE: the needle
    saturated along its axis (Ms of the shipped curve) as magnetic charges ±Ms·A at its
    ends (and where the axial field changes sign), each pulled by μ0·q·H_n of the
    magnets' closed-form field. At 30 mm the needle is saturated over most of its length
    and the estimate is 33.4 mN; the FE gives 32.1 mN (4 % lower: the base is not
    saturated). A scale error in the FE, its loads or units would be far outside 10 %."""
    study, results = coarse_study
    nd = study.needle
    Ms = float(study.material.magnetisation(np.array([1e8]))[0][0])
    depth = 0.03
    s = np.linspace(0.0, depth, 3001)
    H = magnet_source((PAPER_MAGNET,)).field_H(nd.points(s))
    hs = np.einsum("ki,ki->k", H, nd.tangent(s))
    hn = np.einsum("ki,ki->k", H, nd.normal(s))
    q = Ms * np.pi * nd.diameter**2 / 4 * np.sign(hs)  # charge per unit Ms·A with its sign
    F = mu_0 * (q[-1] * hn[-1] - q[0] * hn[0] - np.sum(np.diff(q) * hn[:-1]))
    assert F == pytest.approx(33.4e-3, rel=0.01)
    assert results[0].info["total_force_N"] == pytest.approx(F, rel=0.10)
