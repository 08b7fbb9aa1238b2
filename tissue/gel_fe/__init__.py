"""The gel's foundation stiffnesses from a 3-D linear-elastic FE model (scikit-fem, gmsh OCC).

SI units for all inputs and outputs.

A block of gel holds a straight cylindrical tunnel of the needle's diameter ``d`` along +x
from the entry face (x = 0) to the embedded length ``L``.  The tunnel wall is given a
rigid-section displacement, bonded (no slip):

* **lateral**: ``u = v(x) e_y`` with a deflection mode ``v`` (``LATERAL_MODES``);
* **axial**: ``u = w e_x`` with ``w`` uniform (the needle is axially rigid compared with
  the gel: EA/L ≈ 140 kN/m against k_a·L ≈ 1.5 kN/m for the paper's needles).

The wall reaction r(x) (force per length) then gives the energy-consistent Winkler moduli

    K_T = ∫ r·v dx / ∫ v² dx,      k_a = ∫ r_x·w dx / ∫ w² dx,

both in N/m² (force per length per displacement).  ``∫ r·v dx`` is read as the work of
the wall reactions on the prescribed displacements, ``xᵀKx`` of the discrete system,
which equals twice the strain energy.

**Formulation.**  Mixed displacement–pressure (Taylor–Hood P2/P1), σ = 2G ε(u) − p I,
p = −λ div u:

    [ A    −Bᵀ  ] [u]   [0]      A = ∫ 2G ε(u):ε(v),   B = ∫ q div u,
    [ −B  −M/λ  ] [p] = [0],     M = ∫ p q   (P1 pressure mass matrix)

so ν → 1/2 (1/λ → 0) stays finite: no volumetric locking.  The held unknowns are
eliminated and the rest solved by one sparse LU for every mode (:func:`solver.solve_dirichlet`):
SuperLU on METIS's nested-dissection order, with the diagonal pivots, which the
quasi-definite matrix allows below ν = 1/2.  With SuperLU's own orders the same LU took 6×
MINRES's time; on the nested-dissection order it takes a third of it (21 against 67 CPU s
for two modes on the default 0.38 mm tunnel, 96k unknowns), and the two agree to 2·10⁻⁶.
MINRES, preconditioned by smoothed-aggregation AMG and the lumped pressure mass, stays
available (``solver = "minres"``) and is what ν = 1/2 takes.  The problem is linear in E
for fixed ν and geometry, so it is solved once per unit E and scaled.

**Geometry and mesh.**  The lateral and the axial modes are both symmetric about the
plane z = 0 through the tunnel's axis, so only z ≥ 0 is meshed (u_z = 0 on z = 0).
The cross-section (y, z) is meshed with triangles graded from ``wall_cells``·d at the
tunnel to ``size_far`` at the walls and extruded along x in layers that are thin
(``layer_end``·d) at the entry face and at the tunnel's end and thick (``layer_max``) in
between: the field varies on the scale of d across the tunnel but on the scale of the
mode (centimetres) along it, except within a few diameters of its two ends.  A mesh
with isotropic d/4 elements along a 150 mm tunnel would need millions of unknowns.

**Faces** (:class:`Block`; the default :data:`GEL_BLOCK`, one container face 60 mm off
and the rest far, docs/tissue.md says why): the far end (x = X), the bottom (y = −H_b)
and the side walls (z = ±W) are fixed; the top (y = +H_t) and the entry face (x = 0) are
free; the tunnel's end face (its bottom, at x = L) is free, as
behind a bevel tip the gel is cut, not pushed.  y is vertical here, so the deflection
plane x–y is vertical; the side walls then stay alike for the z-symmetry.

Results are cached on disk (``cache_dir``): a JSON file per input set, named by a hash
of every input that changes the answer, so studies never rerun the FE per sample.

Modules, by concept: :mod:`~tissue.gel_fe.geometry` (the block, the mesh settings, the
lateral modes), :mod:`~tissue.gel_fe.mesh` (the graded, extruded tunnel mesh),
:mod:`~tissue.gel_fe.solver` (the u–p system and its preconditioned solve),
:mod:`~tissue.gel_fe.cache` (the disk cache), :mod:`~tissue.gel_fe.stiffness` (K_T and k_a
of the modes) and :mod:`~tissue.gel_fe.sphere` (the solver's verification).
"""


from tissue.gel_fe.geometry import (
    GEL_BLOCK,
    GEL_MESH,
    LATERAL_MODES,
    PHANTOM_BLOCK,
    Block,
    MeshSettings,
    mode_shape,
)
from tissue.gel_fe.mesh import tunnel_mesh
from tissue.gel_fe.sphere import sphere_force_fe
from tissue.gel_fe.stiffness import (
    FE_NU_RANGE,
    GelFoundation,
    fe_takes_nu,
    gel_foundation,
    gel_foundation_modes,
    is_cached,
)

__all__ = [
    "FE_NU_RANGE",
    "Block",
    "GEL_BLOCK",
    "GEL_MESH",
    "GelFoundation",
    "LATERAL_MODES",
    "MeshSettings",
    "PHANTOM_BLOCK",
    "fe_takes_nu",
    "gel_foundation",
    "gel_foundation_modes",
    "is_cached",
    "mode_shape",
    "sphere_force_fe",
    "tunnel_mesh",
]
