"""Will the needle survive? Its Euler buckling load and its compressive failure load, against the largest force of
a run.

The needle is a solid column of circular section whose radius r(z) follows its profile from the tip (z = 0) to the
base (z = L), clamped in its patch at the base and loaded axially at the tip by the skin's force. The tip end is
either free (before the skin holds it laterally: the conservative case) or pinned (held by the skin once inside).
The critical load is the smallest eigenvalue P of the Euler-Bernoulli stability problem
(E I(z) w'')'' + P w'' = 0, I = pi r^4 / 4, solved with Hermite cubic beam elements (stiffness from E I by
Gauss quadrature, the consistent geometric stiffness of a constant axial force). For a uniform column it converges
to pi^2 E I / (4 L^2) (free tip) and 20.19 E I / L^2 (pinned tip).

The compressive failure load is the strength times the section at the tip radius, pi a^2 (the smallest section the
skin's force crosses). Both, divided by the run's largest needle force, are the needle's safety margins.

Material values are typical handbook ones (ranges in the docs); a needle's own grade, process and, for dissolving
polymers, humidity change them: give ``needle.youngs_modulus_GPa`` and ``needle.compressive_strength_MPa`` when
they are known.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NeedleMaterial:
    youngs_modulus_GPa: float
    compressive_strength_MPa: float
    source: str


#: Typical values (E; the strength in compression, or the yield/fracture strength where that governs).
MATERIALS = {
    "stainless-steel": NeedleMaterial(193.0, 290.0, "AISI 316L, annealed: E 193 GPa, yield 290 MPa (handbook)"),
    "silicon": NeedleMaterial(130.0, 1000.0, "single-crystal Si: E 130 GPa along <100> (169 along <110>), "
                                             "fracture of etched structures about 1 GPa and up (handbook)"),
    "PLA": NeedleMaterial(3.5, 70.0, "poly(lactic acid): E 3-4 GPa, compressive yield about 70 MPa (handbook)"),
    "PGA": NeedleMaterial(7.0, 100.0, "poly(glycolic acid): E about 7 GPa, strength about 100 MPa (handbook)"),
    "PVP": NeedleMaterial(1.5, 30.0, "poly(vinyl pyrrolidone), dissolving, dry: E 1-2 GPa, strength about 30 MPa; "
                                     "falls steeply with humidity (handbook)"),
    "CMC": NeedleMaterial(1.0, 20.0, "carboxymethyl cellulose, dissolving, dry: E about 1 GPa, strength about "
                                     "20 MPa; falls steeply with humidity (handbook)"),
}


def _beam(E: float, radius, L: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Global elastic and geometric stiffness of n Hermite elements on [0, L] (dofs w, w' per node; N, mm)."""
    K = np.zeros((2 * n + 2, 2 * n + 2))
    G = np.zeros_like(K)
    h = L / n
    g = np.array([-1.0, 1.0]) / math.sqrt(3.0)  # 2-point Gauss on [-1, 1]: exact for the cubic's curvatures^2 x I
    for e in range(n):
        z0 = e * h
        ke = np.zeros((4, 4))
        for xi in g:
            s = 0.5 * (xi + 1.0)
            r = radius(z0 + s * h)
            EI = E * math.pi * r**4 / 4.0
            # second derivatives of the Hermite shape functions (w1, t1, w2, t2) in z
            B = np.array([(-6 + 12 * s) / h**2, (-4 + 6 * s) / h, (6 - 12 * s) / h**2, (-2 + 6 * s) / h])
            ke += 0.5 * h * EI * np.outer(B, B)
        ge = np.array([[36, 3 * h, -36, 3 * h], [3 * h, 4 * h * h, -3 * h, -h * h],
                       [-36, -3 * h, 36, -3 * h], [3 * h, -h * h, -3 * h, 4 * h * h]]) / (30.0 * h)
        idx = slice(2 * e, 2 * e + 4)
        K[idx, idx] += ke
        G[idx, idx] += ge
    return K, G


def critical_load(radius, length_mm: float, E_MPa: float, tip: str = "free", n: int = 200) -> float:
    """Euler buckling load (N) of a column of radius ``radius(z)`` (mm; z from the tip) clamped at z = L, the tip
    ``free`` or ``pinned``."""
    K, G = _beam(E_MPa, radius, length_mm, n)
    fixed = {2 * n, 2 * n + 1} | ({0} if tip == "pinned" else set())
    keep = [i for i in range(K.shape[0]) if i not in fixed]
    K, G = K[np.ix_(keep, keep)], G[np.ix_(keep, keep)]
    Lc = np.linalg.cholesky(K)  # K v = P G v  ->  (L^-1 G L^-T) y = (1/P) y
    Li = np.linalg.inv(Lc)
    mu = np.linalg.eigvalsh(Li @ G @ Li.T)
    return float(1.0 / mu.max())


def profile(shape) -> tuple:
    """(radius(z) in mm with z the height above the tip, the radius the compressive load crosses) of a
    :mod:`skinfem.needle` shape."""
    pts = shape.outline(2000)
    z, r = pts[:, 1], pts[:, 0]
    order = np.argsort(z)
    z, r = z[order], r[order]
    floor = shape.tip_radius  # the thin end of a rounded tip carries no bending: the column starts at the tip radius

    def radius(height: float) -> float:
        return max(float(np.interp(height, z, r)), floor)

    return radius, shape.tip_radius


@dataclass(frozen=True)
class Margins:
    material: str
    buckling_free_N: float
    buckling_pinned_N: float
    failure_N: float
    force_N: float

    @property
    def buckling_margin(self) -> float:
        """Free-tip buckling load over the largest needle force (the conservative margin)."""
        return self.buckling_free_N / self.force_N if self.force_N > 0 else math.inf

    @property
    def failure_margin(self) -> float:
        return self.failure_N / self.force_N if self.force_N > 0 else math.inf


@functools.lru_cache(maxsize=16)
def _column(shape) -> tuple[float, float, float]:
    """The free- and pinned-tip buckling loads of ``shape`` (a frozen :mod:`skinfem.needle` shape) for E = 1 MPa
    (N/MPa), and the radius its compressive load crosses (mm): the loads are linear in E, so one eigenproblem per
    tip condition serves every material."""
    radius, a = profile(shape)
    return critical_load(radius, shape.length, 1.0, "free"), critical_load(radius, shape.length, 1.0, "pinned"), a


def margins(shape, material: NeedleMaterial, force_N: float, name: str = "") -> Margins:
    """The needle's buckling (free and pinned tip) and compressive failure loads against ``force_N``."""
    E = material.youngs_modulus_GPa * 1e3  # MPa
    free, pinned, a = _column(shape)
    return Margins(name, E * free, E * pinned, material.compressive_strength_MPa * math.pi * a * a, force_N)
