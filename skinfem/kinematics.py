"""Kinematics behind one interface for 3D, 2D axisymmetric (r, z) and 2D plane strain (x, z).

In 2D the second coordinate is the vertical z (the needle moves along -z); the axisymmetric first coordinate is r.
The deformation gradient is always returned as a 3x3 tensor, so the material laws are written once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import ufl


@dataclass(frozen=True)
class Kinematics:
    """``kind``: 'axisymmetric', 'plane-strain' or '3d'. ``X`` is the reference position (ufl.SpatialCoordinate).
    The plane-strain model is per unit thickness (forces in N per mm of thickness) times ``thickness`` (mm)."""

    kind: str
    X: ufl.core.expr.Expr
    thickness: float = 1.0

    @property
    def gdim(self) -> int:
        return 3 if self.kind == "3d" else 2

    @property
    def vertical(self) -> int:
        """Index of the vertical (needle) axis."""
        return self.gdim - 1

    def F(self, u) -> ufl.core.expr.Expr:
        """3x3 deformation gradient of the displacement ``u``."""
        g = ufl.grad(u)
        if self.kind == "3d":
            return ufl.Identity(3) + g
        hoop = 1.0 + u[0] / self.X[0] if self.kind == "axisymmetric" else 1.0
        return ufl.as_tensor([[1.0 + g[0, 0], g[0, 1], 0.0],
                              [g[1, 0], 1.0 + g[1, 1], 0.0],
                              [0.0, 0.0, hoop]])

    def small_strain(self, u) -> ufl.core.expr.Expr:
        """3x3 small strain sym(F - I) of the displacement (or velocity) ``u``, written linearly in ``u`` (a form
        with a test or trial function in it then has one arity): the hoop strain u_r / r in axisymmetry."""
        g = ufl.grad(u)
        if self.kind == "3d":
            return ufl.sym(g)
        hoop = u[0] / self.X[0] if self.kind == "axisymmetric" else 0.0
        return ufl.sym(ufl.as_tensor([[g[0, 0], g[0, 1], 0.0], [g[1, 0], g[1, 1], 0.0], [0.0, 0.0, hoop]]))

    def weight(self) -> ufl.core.expr.Expr | float:
        """Volume/area element factor: 2 pi r in axisymmetry, the thickness in plane strain, 1 in 3D."""
        if self.kind == "axisymmetric":
            return 2.0 * math.pi * self.X[0]
        if self.kind == "plane-strain":
            return self.thickness
        return 1.0

    def position(self, u) -> ufl.core.expr.Expr:
        """Current position X + u (in-plane components in 2D)."""
        return self.X + u
