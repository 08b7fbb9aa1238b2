"""The magnets' free-space field tabulated once in the needle's plane, then interpolated.

The wire study model (:mod:`pipeline.study_models`) moves the magnets for every sample;
the recoil-permeability moment method takes seconds per needle, so the exact field is
tabulated once per study and translated for each sample's datums: the field of a moved
magnet at a point is the field of the unmoved one at the point moved back.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

__all__ = ["PLANE_SPACING", "PlaneField"]

#: Grid spacing (m) of the tabulated source field in the needle's plane: bicubic
#: interpolation on it is within 1e-4 of the exact field (tests/test_study.py).
PLANE_SPACING = 1.5e-3


@dataclass(frozen=True)
class PlaneField:
    """The magnets' H and ∇H tabulated on a grid of the needle's plane z = 0 and
    interpolated by bicubic splines; ``delta`` (m) translates the magnets.

    x, y : (nx,), (ny,) m; values : (nx, ny, 12), H (A/m) then ∇H (A/m², row-major).
    The exact field is tabulated once per study (it takes seconds to minutes for the
    recoil-permeability cells); each sample then costs an interpolation.
    """

    x: Any
    y: Any
    values: Any
    delta: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def build(cls, field, x_range, y_range, spacing: float = PLANE_SPACING) -> PlaneField:
        import numpy as np

        x = np.arange(x_range[0] - 2 * spacing, x_range[1] + 3 * spacing, spacing)
        y = np.arange(y_range[0] - 2 * spacing, y_range[1] + 3 * spacing, spacing)
        X, Y = np.meshgrid(x, y, indexing="ij")
        H, g = field.field_and_gradient(np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)])
        values = np.concatenate([H, g.reshape(-1, 9)], axis=1).reshape(x.size, y.size, 12)
        return cls(x, y, values)

    def moved(self, delta) -> PlaneField:
        return dataclasses.replace(self, delta=tuple(float(v) for v in delta))

    @functools.cached_property
    def _splines(self):
        from scipy.interpolate import RectBivariateSpline

        return [RectBivariateSpline(self.x, self.y, self.values[:, :, k]) for k in range(12)]

    def field_and_gradient(self, points):
        import numpy as np

        p = np.asarray(points, float) - np.asarray(self.delta)
        if np.any(np.abs(p[:, 2]) > 1e-12):
            raise ValueError("PlaneField: points must lie in the plane z = 0")
        if (p[:, 0].min() < self.x[0] or p[:, 0].max() > self.x[-1]
                or p[:, 1].min() < self.y[0] or p[:, 1].max() > self.y[-1]):
            raise ValueError("PlaneField: a needle point lies outside the tabulated plane")
        v = np.stack([s.ev(p[:, 0], p[:, 1]) for s in self._splines], axis=1)
        return v[:, :3], v[:, 3:].reshape(-1, 3, 3)
