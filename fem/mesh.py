"""Loading a mesh written by :func:`fem.gmsh_model.mesh_geometry` as a scikit-fem mesh.

meshio reads the gmsh file and scikit-fem's ``from_meshio`` turns it into a ``MeshTet``
whose named physical groups become ``subdomains`` (volumes) and ``boundaries``
(surfaces). Every expected group is checked by name; the groups must partition the
tetrahedra. SI units (m).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

__all__ = ["FemMesh", "load_mesh"]


@dataclasses.dataclass(frozen=True)
class FemMesh:
    """A loaded tetrahedral mesh with its named groups.

    mesh : the scikit-fem ``MeshTet`` (subdomains ``magnet_<i>``, ``needle_<k>``, ``air``;
        boundary ``outer``). groups : name → element indices of the volume groups.
    p : (3, n) node coordinates, m.  t : (4, e) tetrahedra.  outer : (3, f) outer-box
    triangles (views of the scikit-fem mesh).
    """

    mesh: object
    groups: dict

    @property
    def p(self) -> np.ndarray:
        return self.mesh.p

    @property
    def t(self) -> np.ndarray:
        return self.mesh.t

    @property
    def outer(self) -> np.ndarray:
        return self.mesh.facets[:, self.mesh.boundaries["outer"]]

    def needle_segments(self) -> list[np.ndarray]:
        k = 0
        out = []
        while f"needle_{k}" in self.groups:
            out.append(self.groups[f"needle_{k}"])
            k += 1
        return out


def load_mesh(path: str | Path, n_magnets: int, n_segments: int) -> FemMesh:
    """Read a mesh written by :func:`fem.gmsh_model.mesh_geometry`; check every group by name."""
    import meshio
    from skfem.io.meshio import from_meshio

    msh = meshio.read(str(path))
    names = {name for name in msh.field_data if name != "gmsh:bounding_entities"}
    expected = [f"magnet_{i}" for i in range(n_magnets)] + [
        f"needle_{k}" for k in range(n_segments)
    ]
    missing = [n for n in [*expected, "air", "outer"] if n not in names]
    if missing:
        raise ValueError(
            f"{path}: mesh lacks the physical groups {', '.join(missing)} (stale mesh?)"
        )
    extra = sorted(names - {*expected, "air", "outer"})
    if extra:
        raise ValueError(
            f"{path}: mesh has unexpected groups {', '.join(extra)} (built for another config?)"
        )
    mesh = from_meshio(msh)
    used = np.zeros(mesh.p.shape[1], bool)
    used[mesh.t.ravel()] = True
    if not used.all():
        mesh = mesh.remove_unused_nodes()
    if "outer" not in (mesh.boundaries or {}):
        raise ValueError(f"{path}: the outer triangles are not faces of the tetrahedra")
    sub = mesh.subdomains or {}
    groups = {n: np.sort(np.asarray(sub.get(n, []), dtype=np.int64)) for n in [*expected, "air"]}
    all_el = np.concatenate(list(groups.values()))
    if all_el.size != mesh.t.shape[1] or np.unique(all_el).size != all_el.size:
        raise ValueError(f"{path}: some tetrahedra are in no group or in two")
    empty = [n for n, g in groups.items() if len(g) == 0]
    if empty:
        raise ValueError(f"{path}: physical groups {', '.join(empty)} have no elements")
    return FemMesh(mesh=mesh, groups=groups)
