"""Foundation stiffnesses from elasticity (tissue.foundation, tissue.gel_fe) and E_T from a
record (tissue.modulus): closed forms against their limits and scalings, the u–p FE against
an exact elastic solution and the incompressible limit, the bootstrap against seed scatter."""

import math

import numpy as np
import pytest

from tissue import foundation as fd
from tissue.gel_fe import Block, MeshSettings, gel_foundation, sphere_force_fe
from tissue.indentation import oliver_pharr
from tissue.modulus import modulus_from_record
from tissue.synthetic import indentation_record

E, NU, D, L = 25.6e3, 0.49, 0.51e-3, 0.15
EI = fd.needle_bending_stiffness(190e9, D)


# ------------------------------------------------------------------ closed forms ---
def test_vesic_scales_as_its_formula_and_embedded_doubles_it():
    k = fd.vesic(E, NU, D, EI)
    assert fd.vesic(2 * E, NU, D, EI) == pytest.approx(2 ** (13 / 12) * k, rel=1e-12)
    assert fd.vesic(E, NU, D, 2 * EI) == pytest.approx(2 ** (-1 / 12) * k, rel=1e-12)
    assert fd.vesic(E, NU, 2 * D, EI) == pytest.approx(2 ** (1 / 3) * k, rel=1e-12)
    assert fd.vesic(E, 0.0, D, EI) == pytest.approx(k * (1 - NU**2), rel=1e-12)
    emb = fd.foundation("vesic_embedded", E, NU, D, EI, L)
    assert emb.K_T == pytest.approx(fd.EMBEDDED_FACTOR * k, rel=1e-12)


def test_glick_is_linear_in_E_finite_at_half_and_softens_with_length():
    k = fd.glick(E, 0.5, D, L)
    assert math.isfinite(k) and k > 0
    assert k == pytest.approx(22.4 * E * 0.5 / (1.5 * 1.0 * (2 * math.log(2 * L / D) - 0.433)))
    assert fd.glick(3 * E, 0.5, D, L) == pytest.approx(3 * k, rel=1e-12)
    assert fd.glick(E, 0.5, D, 2 * L) < k  # the log: a longer pile spreads wider


def test_baguelin_tends_to_the_plane_strain_kelvin_log():
    """b ≫ r0: k → 8πG(1−ν)/((3−4ν) ln(b/r0)), the 2-D Kelvin solution's log."""
    r0 = D / 2
    G = fd.shear_modulus(E, 0.3)
    errs = []
    for b in (1e2 * r0, 1e4 * r0, 1e8 * r0):
        kelvin = 8 * math.pi * G * 0.7 / (1.8 * math.log(b / r0))
        errs.append(abs(fd.baguelin(E, 0.3, D, b) / kelvin - 1))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.02
    # at ν = 1/2 the bracket is ln(b/r0) − q exactly
    b = 50 * r0
    q = (b * b - r0 * r0) / (b * b + r0 * r0)
    assert fd.baguelin(E, 0.5, D, b) == pytest.approx(
        4 * math.pi * fd.shear_modulus(E, 0.5) / (math.log(b / r0) - q), rel=1e-12)


def test_baguelin_equals_the_displacement_field_fit():
    """The closed form against a numerical fit of the four plane-strain fields to the
    boundary conditions (u = e at r0, 0 at b), solved as a linear system."""
    for nu in (0.0, 0.3, 0.49):
        r0, b = D / 2, 40 * D
        kap, m = 3 - 4 * nu, (6 - 8 * nu) / (5 - 4 * nu)

        def rows(r, r0=r0, kap=kap, m=m):
            return [[1, -kap * math.log(r / r0), r0**2 / r**2, r**2 / r0**2],
                    [0, 1, -2 * r0**2 / r**2, -m * r**2 / r0**2]]

        c = np.linalg.solve(np.array(rows(r0) + rows(b)), [1.0, 0, 0, 0])
        G = fd.shear_modulus(E, nu)
        assert fd.baguelin(E, nu, D, b) == pytest.approx(8 * math.pi * G * (1 - nu) * c[1],
                                                         rel=1e-10)


def test_randolph_wroth_is_finite_at_half_and_matches_its_formula():
    k = fd.randolph_wroth(E, 0.5, D, L)
    G = E / 3.0
    assert k == pytest.approx(2 * math.pi * G / math.log(1.25 * L / (D / 2)), rel=1e-12)
    assert fd.randolph_wroth(2 * E, 0.5, D, L) == pytest.approx(2 * k, rel=1e-12)


def test_sphere_closed_form_limits():
    G = 1.0
    assert fd.sphere_translation_force(G, 0.5, 1.0, 1.0) == pytest.approx(6 * math.pi)
    for nu in (0.0, 0.3, 0.5):
        inf = fd.sphere_translation_force(G, nu, 1.0, 1.0)
        assert fd.sphere_translation_force(G, nu, 1.0, 1.0, b=1e5) == pytest.approx(inf, rel=1e-4)
        # a fixed shell stiffens the sphere: Stokes' wall factor 1.286 at b/a = 10, ν = 1/2
        assert fd.sphere_translation_force(G, nu, 1.0, 1.0, b=10.0) > inf
    ratio = fd.sphere_translation_force(G, 0.5, 1.0, 1.0, 10.0) / (6 * math.pi)
    lam = 0.1  # Happel & Brenner, a sphere in a concentric spherical container
    hb = (1 - lam**5) / (1 - 9 * lam / 4 + 5 * lam**3 / 2 - 9 * lam**5 / 4 + lam**6)
    assert ratio == pytest.approx(hb, rel=1e-9)


def test_decay_length_is_hetenyis_and_proportional_to_d_for_a_round_needle():
    lam = fd.decay_length(E, NU, D, EI)
    assert lam == pytest.approx((4 * EI / (2 * fd.vesic(E, NU, D, EI))) ** 0.25, rel=1e-12)
    EI2 = fd.needle_bending_stiffness(190e9, 2 * D)
    assert fd.decay_length(E, NU, 2 * D, EI2) == pytest.approx(2 * lam, rel=1e-12)


def test_foundation_entry_point_dispatches_and_uses_randolph_wroth_axially():
    for method, k in (("vesic", fd.vesic(E, NU, D, EI)), ("glick", fd.glick(E, NU, D, L)),
                      ("baguelin", fd.baguelin(E, NU, D, L))):
        f = fd.foundation(method, E, NU, D, EI, L)
        assert f.K_T == pytest.approx(k) and f.method == method
        assert f.k_a == pytest.approx(fd.randolph_wroth(E, NU, D, L))
    assert fd.foundation("baguelin", E, NU, D, EI, L, outer_radius=0.01).K_T == pytest.approx(
        fd.baguelin(E, NU, D, 0.01))


@pytest.mark.parametrize("call, field", [
    (lambda: fd.vesic(E, 0.5000001, D, EI), "nu"),
    (lambda: fd.glick(E, -1.0, D, L), "nu"),
    (lambda: fd.glick(0.0, NU, D, L), "E"),
    (lambda: fd.glick(E, NU, 0.0, L), "d"),
    (lambda: fd.glick(E, NU, D, D), "L"),
    (lambda: fd.vesic(E, NU, D, -1.0), "EI"),
    (lambda: fd.baguelin(E, NU, D, D / 4), "outer_radius"),
    (lambda: fd.randolph_wroth(math.nan, NU, D, L), "E"),
    (lambda: fd.foundation("winkler", E, NU, D, EI, L), "method"),
    (lambda: gel_foundation(E, 0.5001, D, L), "nu"),
    (lambda: gel_foundation(E, NU, D, D / 2), "L"),
    (lambda: gel_foundation(E, NU, D, L, mode="tip"), "decay_length"),
    (lambda: gel_foundation(E, NU, D, L, mode="sine"), "mode"),
    (lambda: Block(beyond=0.0, below=1, above=1, half_width=1), "block.beyond"),
])
def test_bad_inputs_are_refused_in_one_line_naming_the_field(call, field):
    with pytest.raises(ValueError, match=rf"^{field}\b") as err:
        call()
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------------- FE ---
@pytest.mark.slow
@pytest.mark.parametrize("nu, tol", [(0.3, 0.01), (0.4999, 0.01)])
def test_sphere_in_a_shell_by_the_up_solver(nu, tol):
    """A rigid sphere translated in a fixed concentric shell (b = 10a): the same u–p
    solver as the tunnel, against the exact elastic solution (coarse mesh: 0.35 % at
    ν = 0.3, 0.004 % at ν = 0.4999, docs/tissue.md)."""
    F, n = sphere_force_fe(nu, a=1.0, b=10.0, size_inner=0.25, growth=0.4)
    exact = fd.sphere_translation_force(1.0, nu, 1.0, 1.0, b=10.0)
    assert n < 20000
    assert F == pytest.approx(exact, rel=tol)


# a small, coarse case (7k unknowns, ~1.5 s a solve): the limit, not the value, is tested
SMALL = dict(d=1e-3, L=10e-3)
SMALL_BLOCK = Block(beyond=5e-3, below=8e-3, above=8e-3, half_width=8e-3)
SMALL_MESH = MeshSettings(wall_cells=0.5, growth=0.8, size_far=5e-3, layer_max=4e-3,
                          layer_ratio=2.5)


@pytest.mark.slow
def test_tunnel_has_a_finite_incompressible_limit_and_scales_with_E(tmp_path):
    ks = [gel_foundation(1.0, nu, SMALL["d"], SMALL["L"], block=SMALL_BLOCK,
                         mesh=SMALL_MESH, cache_dir=tmp_path) for nu in (0.49, 0.499, 0.4999)]
    K = np.array([k.K_T for k in ks])
    ka = np.array([k.k_a for k in ks])
    assert np.all(np.isfinite(K)) and np.all(K > 0) and np.all(ka > 0)
    # converges as ν → 1/2: each step in ν (10× closer) moves K_T far less than the last
    assert abs(K[2] - K[1]) < 0.2 * abs(K[1] - K[0])
    assert abs(ka[2] - ka[1]) < 0.2 * abs(ka[1] - ka[0]) + 1e-9 * ka[1]
    assert abs(K[2] / K[1] - 1) < 0.01
    # linear in E: the cache holds per-unit-E values and scales them
    again = gel_foundation(7.0, 0.49, SMALL["d"], SMALL["L"], block=SMALL_BLOCK,
                           mesh=SMALL_MESH, cache_dir=tmp_path)
    assert again.cached and again.K_T == pytest.approx(7 * K[0], rel=1e-12)
    assert again.k_a == pytest.approx(7 * ka[0], rel=1e-12)


@pytest.mark.slow
def test_modes_solved_together_are_the_modes_solved_apart(tmp_path):
    """gel_foundation_modes shares one assembly and AMG hierarchy between the modes; each
    result is what gel_foundation gives alone, and lands in the cache under its key."""
    from tissue.gel_fe import gel_foundation_modes

    tiny = MeshSettings(wall_cells=1.0, growth=1.2, size_far=6e-3, layer_max=5e-3,
                        layer_ratio=3.0)  # a coarse mesh: the sharing is tested, not values
    small = dict(block=SMALL_BLOCK, mesh=tiny, cache_dir=tmp_path)
    modes = [("uniform", None), ("tip", 3e-3), ("tip", 4e-3)]
    first = gel_foundation(2.0, 0.49, SMALL["d"], SMALL["L"], mode="tip", decay_length=4e-3,
                           **small)  # alone, cached
    together = gel_foundation_modes(2.0, 0.49, SMALL["d"], SMALL["L"], modes=modes, **small)
    assert [r.cached for r in together] == [False, False, True]
    assert together[2].K_T == first.K_T and together[2].k_a == first.k_a
    assert together[0].k_a == pytest.approx(first.k_a, rel=1e-8)  # the same axial solve
    assert together[1].K_T != first.K_T  # the decay length matters
    for (mode, lam), r in zip(modes, together, strict=True):
        again = gel_foundation(2.0, 0.49, SMALL["d"], SMALL["L"], mode=mode, decay_length=lam,
                               **small)
        assert again.cached and again.K_T == r.K_T and again.k_a == r.k_a


@pytest.mark.parametrize("nu", [0.3, 0.49, 0.4999])
def test_the_sparse_lu_and_minres_give_one_foundation(tmp_path, nu):
    """Two independent linear solves of the same u–p system: the sparse LU on METIS's order
    (the default below ν = 1/2) and AMG-preconditioned MINRES to 1e-10 agree on K_T and k_a,
    each cached under its own key; at ν = 1/2 the default is MINRES and the LU is refused."""
    from tissue.gel_fe import gel_foundation_modes

    tiny = MeshSettings(wall_cells=1.0, growth=1.2, size_far=6e-3, layer_max=5e-3,
                        layer_ratio=3.0)
    small = dict(modes=[("tip", 3e-3)], block=SMALL_BLOCK, mesh=tiny, cache_dir=tmp_path)
    lu, = gel_foundation_modes(1.0, nu, SMALL["d"], SMALL["L"], **small)
    it, = gel_foundation_modes(1.0, nu, SMALL["d"], SMALL["L"], solver="minres", **small)
    assert not lu.cached and not it.cached  # two keys
    assert lu.K_T == pytest.approx(it.K_T, rel=1e-6)
    assert lu.k_a == pytest.approx(it.k_a, rel=1e-6)
    assert lu.K_T != it.K_T  # two solves, not one read twice


def test_the_sparse_lu_is_refused_at_half_and_auto_takes_minres():
    from scipy.sparse import identity

    from tissue.gel_fe import solver

    with pytest.raises(ValueError, match="nu < 0.5"):
        solver._direct(identity(3, format="csr"), 0.5)
    with pytest.raises(ValueError, match="method = 'lu'"):
        solver.choose_method("lu", 0.49, 10)
    assert solver.choose_method("auto", 0.49, 96_000) == "direct"
    assert solver.choose_method("auto", 0.5, 96_000) == "minres"
    big = solver.DIRECT_MAX_UNKNOWNS + 1  # a refined mesh's LU would not fit in memory
    assert solver.choose_method("auto", 0.49, big) == "minres"
    assert solver.choose_method("direct", 0.49, big) == "direct"


# ------------------------------------------------------------- E_T from a record ---
def _paper_record(seed=0):
    return indentation_record(25.6e3, 0.5, seed=seed, hysteresis=0.15)


def test_modulus_from_the_paper_like_record_is_within_its_uncertainty():
    rec = _paper_record()
    r = modulus_from_record((rec.depth, rec.force), poisson=0.5, n_boot=100)
    assert r.E_ci[0] < 25.6e3 < r.E_ci[1]
    assert abs(r.E - 25.6e3) < 2 * r.E_std
    assert 0.002 < r.E_std / r.E < 0.02
    assert r.noise == pytest.approx(2e-3, rel=0.15)  # the record's 2 mN noise
    lo, hi = r.fit_window
    assert 0 < lo < hi and r.fit_load_window[0] < r.fit_load_window[1]


def test_bootstrap_spread_matches_the_scatter_over_noise_seeds():
    Es = []
    for seed in range(10, 22):
        rec = _paper_record(seed)
        Es.append(oliver_pharr(rec.depth, rec.force, poisson=0.5).E)
    rec = _paper_record(3)
    r = modulus_from_record((rec.depth, rec.force), poisson=0.5, n_boot=100)
    assert 0.5 < r.E_std / np.std(Es, ddof=1) < 2.0


def test_modulus_reads_a_csv_in_mm(tmp_path):
    rec = _paper_record()
    path = tmp_path / "ind.csv"
    np.savetxt(path, np.c_[rec.depth * 1e3, rec.force], delimiter=",",
               header="depth_mm,force_N", comments="")
    r = modulus_from_record(path, poisson=0.5, n_boot=20)
    assert r.E == pytest.approx(oliver_pharr(rec.depth, rec.force, poisson=0.5).E, rel=1e-9)
    path_m = tmp_path / "ind_m.csv"
    np.savetxt(path_m, np.c_[rec.depth * 1e-3, rec.force], delimiter=",",
               header="depth_mm,force_N", comments="")
    with pytest.raises(ValueError, match="^depth_mm: .*metres"):
        modulus_from_record(path_m, poisson=0.5)


@pytest.mark.parametrize("mangle, match", [
    (lambda h, P: (h[:30], P[:30]), "^depth_mm: only 30 points"),
    (lambda h, P: (h * 1e3, P), "^depth_mm: .*given in mm"),
    (lambda h, P: (h, -P), "^force_N: the force at the deepest point"),
    (lambda h, P: (h, np.where(np.arange(P.size) > P.size - 40, P - 0.5, P)),
     "^force_N: forces reach"),
    (lambda h, P: (np.r_[h[:200], h[150], h[200:]], np.r_[P[:200], P[150], P[200:]]),
     "^depth_mm: the loading branch must advance"),
])
def test_what_is_not_an_indentation_curve_is_refused(mangle, match):
    rec = _paper_record()
    h, P = mangle(rec.depth.copy(), rec.force.copy())
    with pytest.raises(ValueError, match=match) as err:
        modulus_from_record((h, P), poisson=0.5, n_boot=20)
    assert "\n" not in str(err.value)
