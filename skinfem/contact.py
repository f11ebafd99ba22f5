"""Frictionless penalty contact of the skin surface against the analytic needle.

Energy per reference area: 1/2 k <-g>^2, g the signed distance of the current surface point from the needle, k the
penalty (N/mm^3). The contact pressure is p = k <-g> (MPa, per reference area); the force on the needle is the
integral of -p grad(g) (N); the penetration (-g where g < 0) shows how well the penalty enforces contact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ufl

from .needle import needle_coordinates, signed_distance


@dataclass
class PenaltyContact:
    shape: Any  # a skinfem.needle shape
    kind: str  # 'axisymmetric', 'plane-strain' or '3d'
    penalty: float  # N/mm^3
    tip_height: Any  # dolfinx Constant: current height of the needle tip (mm)

    def gap(self, x):
        return signed_distance(self.shape, x, self.tip_height, self.kind)

    def penetration(self, x):
        g = self.gap(x)
        return ufl.conditional(ufl.lt(g, 0.0), -g, 0.0)

    def energy_density(self, x):
        """Penalty energy per reference area (mJ/mm^2) at current positions x."""
        pen = self.penetration(x)
        return 0.5 * self.penalty * pen * pen

    def pressure(self, x):
        return self.penalty * self.penetration(x)

    def backing_force_density(self, x, axis: int):
        """Axial force on the patch's backing per reference area (+ = pushing it back up; 0 without a backing):
        where the backing is the part of the needle's surface nearest to x and x is past it."""
        rho, zeta, _ = needle_coordinates(x, self.tip_height, self.kind)
        gp = self.shape.backing_gap(rho, zeta)
        if gp is None:
            return ufl.as_ufl(0.0)
        return ufl.conditional(ufl.le(gp, self.gap(x)), self.needle_force_density(x, axis), 0.0)

    def needle_force_density(self, x, axis: int):
        """Axial force on the needle per reference area (+ = pushing the needle back up)."""
        xv = ufl.variable(x)
        g = self.gap(xv)
        n = ufl.diff(g, xv)
        return -self.penalty * ufl.conditional(ufl.lt(g, 0.0), -g, 0.0) * n[axis]
