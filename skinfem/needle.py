"""Rigid needle shapes as analytic signed distances, and the needle's prescribed motion.

Needle-local coordinates: rho >= 0 is the distance from the needle axis, zeta the height above the tip (the lowest
point). The signed distance is > 0 outside the needle, < 0 inside, in mm. Each shape is written once against a small
set of operations, so the same formula serves UFL (forms) and numpy (post-processing and tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import dolfinx
import numpy as np
import ufl

NUMPY = SimpleNamespace(sqrt=np.sqrt, where=np.where, max=np.maximum, min=np.minimum, And=np.logical_and,
                        lt=np.less, gt=np.greater)
UFL = SimpleNamespace(sqrt=ufl.sqrt, where=ufl.conditional, max=ufl.max_value, min=ufl.min_value, And=ufl.And,
                      lt=ufl.lt, gt=ufl.gt)


@dataclass(frozen=True)
class RoundedCone:
    """Cone with a spherical tip of radius ``tip_radius`` tangent to the flanks; the flanks pass through the base
    circle of radius ``base_radius`` at ``length`` above the tip (mm). ``base_radius == tip_radius``: a cylinder
    with a hemispherical tip (half-angle 0; in plane strain a parallel-sided blade with a round edge)."""

    tip_radius: float
    base_radius: float
    length: float

    @property
    def half_angle(self) -> float:
        """Flank half-angle (rad): the flank is the tangent from the base rim to the tip sphere."""
        R, Rb, L = self.tip_radius, self.base_radius, self.length
        d = math.hypot(Rb, L - R)
        return math.atan2(Rb, L - R) - math.asin(R / d)

    def numbers(self) -> dict[str, float]:
        """The numbers the signed distance reads: tip radius (mm), cosine and sine of the half-angle."""
        th = self.half_angle
        return dict(R=self.tip_radius, cos=math.cos(th), sin=math.sin(th))

    def sdf(self, rho, zeta, ops=UFL, r2=None, k=None):
        """Signed distance; ``r2`` (optional) is rho^2 computed without a square root; ``k``: :meth:`numbers` or
        the same as dolfinx Constants (:class:`SymbolicNeedle`)."""
        k = self.numbers() if k is None else k
        R, c, s = k["R"], k["cos"], k["sin"]
        r2 = rho * rho if r2 is None else r2
        sphere = ops.sqrt(r2 + (zeta - R) ** 2) - R
        flank = rho * c - (zeta - R) * s - R  # the tangent plane (line) of the flanks
        in_cap = ops.lt(rho * s + (zeta - R) * c, 0.0)
        return ops.where(in_cap, sphere, flank)

    def outline(self, n: int = 400) -> np.ndarray:
        """Points (rho, zeta) along the profile from the tip to the base (mm)."""
        R, th = self.tip_radius, self.half_angle
        phi = np.linspace(-math.pi / 2, -th, n // 4)
        cap = np.c_[R * np.cos(phi), R + R * np.sin(phi)]
        s = np.linspace(0.0, (self.length - cap[-1, 1]) / math.cos(th), n)
        return np.r_[cap, cap[-1] + np.c_[s * math.sin(th), s * math.cos(th)]]

    def contact_radius_at(self, depth: float) -> float:
        """Radius (mm) where the undeformed surface meets the needle when its tip is ``depth`` below it."""
        R, th = self.tip_radius, self.half_angle
        if depth <= R * (1.0 - math.sin(th)):
            return math.sqrt(max(0.0, 2.0 * R * depth - depth * depth))
        return (depth - R) * math.tan(th) + R / math.cos(th)

    def backing_gap(self, rho, zeta, ops=UFL, k=None):
        """No backing: None (see :class:`Backed`)."""
        return None


@dataclass(frozen=True)
class Frustum:
    """Truncated cone: flat tip of radius ``tip_radius``, flanks reaching ``base_radius`` at ``length`` (mm)."""

    tip_radius: float
    base_radius: float
    length: float

    @property
    def half_angle(self) -> float:
        return math.atan2(self.base_radius - self.tip_radius, self.length)

    def numbers(self) -> dict[str, float]:
        """The numbers the signed distance reads: tip radius (mm), cosine and sine of the half-angle."""
        th = self.half_angle
        return dict(a=self.tip_radius, cos=math.cos(th), sin=math.sin(th))

    def sdf(self, rho, zeta, ops=UFL, r2=None, k=None):
        k = self.numbers() if k is None else k
        a, c, s = k["a"], k["cos"], k["sin"]
        flank = (rho - a) * c - zeta * s
        corner_dist = ops.sqrt((rho - a) ** 2 + zeta**2)
        corner = ops.And(ops.gt(rho, a), ops.And(ops.lt(zeta, 0.0), ops.lt((rho - a) * s + zeta * c, 0.0)))
        return ops.where(corner, corner_dist, ops.max(-zeta, flank))

    def outline(self, n: int = 400) -> np.ndarray:
        a, th = self.tip_radius, self.half_angle
        s = np.linspace(0.0, self.length / math.cos(th), n)
        return np.r_[np.c_[np.linspace(0.0, a, n // 4), np.zeros(n // 4)],
                     np.c_[a + s * math.sin(th), s * math.cos(th)]]

    def contact_radius_at(self, depth: float) -> float:
        return self.tip_radius + depth * math.tan(self.half_angle)

    def backing_gap(self, rho, zeta, ops=UFL, k=None):
        """No backing: None (see :class:`Backed`)."""
        return None


@dataclass(frozen=True)
class Backed:
    """A needle on its patch's backing: the union of the needle and a rigid plate whose flat face, a disk of
    ``radius`` about the needle axis (a strip of half-width ``radius`` in plane strain), lies in the plane through
    the needle's base (``length`` above the tip). The skin's top meets it once the needle is in to its base: what
    ends a real insertion."""

    needle: RoundedCone | Frustum
    radius: float

    @property
    def length(self) -> float:
        return self.needle.length

    @property
    def tip_radius(self) -> float:
        return self.needle.tip_radius

    def numbers(self) -> dict[str, float]:
        """The needle's numbers, and the plate's height above the tip and radius (mm)."""
        return dict(self.needle.numbers(), length=self.needle.length, plate=self.radius)

    def backing_gap(self, rho, zeta, ops=UFL, k=None):
        """Signed distance from the plate (mm, > 0 outside): from its face below the disk, from its rim below and
        beside it, from the nearer of its face and side inside it."""
        k = self.numbers() if k is None else k
        below, side = k["length"] - zeta, rho - k["plate"]
        rim = ops.sqrt(side**2 + below**2 + 1e-18)
        outside = ops.where(ops.lt(side, 0.0), below, rim)
        return ops.where(ops.gt(below, 0.0), outside, ops.max(below, side))

    def sdf(self, rho, zeta, ops=UFL, r2=None, k=None):
        return ops.min(self.needle.sdf(rho, zeta, ops=ops, r2=r2, k=k), self.backing_gap(rho, zeta, ops=ops, k=k))

    def outline(self, n: int = 400) -> np.ndarray:
        return self.needle.outline(n)

    def contact_radius_at(self, depth: float) -> float:
        return self.needle.contact_radius_at(depth)


Shape = RoundedCone | Frustum | Backed


class SymbolicNeedle:
    """A shape whose signed distance reads its numbers as dolfinx Constants on ``msh``: the forms of every needle of
    one kind (rounded cone, frustum, on a backing or not) are one compiled kernel, whatever its dimensions."""

    def __init__(self, shape: Shape, msh):
        self.shape = shape
        self.k = {name: dolfinx.fem.Constant(msh, value) for name, value in shape.numbers().items()}

    def sdf(self, rho, zeta, ops=UFL, r2=None):
        return self.shape.sdf(rho, zeta, ops=ops, r2=r2, k=self.k)

    def backing_gap(self, rho, zeta, ops=UFL):
        return self.shape.backing_gap(rho, zeta, ops=ops, k=self.k)


def make_needle(needle) -> Shape:
    """Shape from a :class:`skinfem.scene.Needle` (on its backing if the scene has one)."""
    if needle.shape == "frustum":
        shape: RoundedCone | Frustum = Frustum(needle.tip_radius_mm, needle.base_radius_mm, needle.length_mm)
    else:
        shape = RoundedCone(needle.tip_radius_mm, needle.base_radius_mm, needle.length_mm)
    return Backed(shape, needle.backing_radius_mm) if needle.backing_radius_mm is not None else shape


def needle_coordinates(x, tip_height, kind: str, ops=UFL):
    """(rho, zeta, rho^2) of the current points ``x`` (2D (r|x, z) or 3D (x, y, z)) for the needle whose tip is at
    height ``tip_height`` on the axis."""
    if kind == "3d":
        r2 = x[0] ** 2 + x[1] ** 2
        return ops.sqrt(r2 + 1e-18), x[2] - tip_height, r2
    rho = x[0] if ops is UFL else np.abs(x[0])
    return rho, x[1] - tip_height, rho * rho


def signed_distance(shape, x, tip_height, kind: str, ops=UFL):
    """Signed distance of the current points ``x`` (2D (r|x, z) or 3D (x, y, z)) from the needle whose tip is at
    height ``tip_height`` on the axis."""
    rho, zeta, r2 = needle_coordinates(x, tip_height, kind, ops)
    return shape.sdf(rho, zeta, ops=ops, r2=r2)
