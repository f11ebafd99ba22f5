"""Compressible N-term Ogden hyperelasticity, written as an energy in UFL.

Abaqus convention: W = sum_i 2 mu_i/alpha_i^2 (l1^a_i + l2^a_i + l3^a_i - 3) + U(J), with lk the principal stretches
of the isochoric part F_bar = J^(-1/3) F, so sum mu_i is the initial shear modulus (MPa). Volumetric part
U(J) = kappa/4 (J^2 - 1 - 2 ln J): U'(1) = 0, U''(1) = kappa, and U -> infinity as J -> 0, so crushed elements
resist and a non-positive J yields NaN, which the solver reports to SNES as a domain error.

UFL has no eigen-decomposition: the eigenvalues c_k = lk^2 of C_bar are computed in closed form (the trigonometric
solution of the characteristic cubic). Where they nearly coincide, the symmetric function sum_k f(c_k) is replaced by
its Taylor expansion about the mean eigenvalue (exact to 4th order in the deviator), which is a polynomial in C and
so has a finite, correct gradient and Hessian at F = I. Where exactly two coincide (uniaxial states), the cosine of
the Lode-like angle is kept inside (-1, 1) by a margin: its gradient vanishes there, so stresses stay exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import ufl

#: Switch to the Taylor branch when tr(dev(C_bar)^2) < TAYLOR_TOL * mean^2.
TAYLOR_TOL = 1e-8
#: Margin keeping cos(3 theta) strictly inside (-1, 1) for the arccos.
ACOS_MARGIN = 1e-12


def _f_and_derivs(c, a: float):
    """f(c) = c^(a/2) = lambda^a and its first four derivatives in c."""
    e = a / 2.0
    return (c**e, e * c ** (e - 1), e * (e - 1) * c ** (e - 2), e * (e - 1) * (e - 2) * c ** (e - 3),
            e * (e - 1) * (e - 2) * (e - 3) * c ** (e - 4))


def principal_sum(Cbar, alphas: Sequence[float], coeffs: Sequence[float]):
    """sum_i coeffs_i * sum_k c_k^(alpha_i/2) for the eigenvalues c_k of the symmetric 3x3 tensor Cbar."""
    I = ufl.Identity(3)
    m = ufl.tr(Cbar) / 3.0
    B = Cbar - m * I
    s2 = ufl.inner(B, B)
    detB = ufl.det(B)
    near = ufl.lt(s2, TAYLOR_TOL * m * m)
    # exact branch, fed safe values where the Taylor branch is taken (both branches are evaluated)
    s2_safe = ufl.conditional(near, TAYLOR_TOL * m * m, s2)
    p = ufl.sqrt(s2_safe / 6.0)
    r = detB / (2.0 * p**3)
    r = ufl.max_value(ufl.min_value(r, 1.0 - ACOS_MARGIN), -1.0 + ACOS_MARGIN)
    phi = ufl.acos(r) / 3.0
    eig = [m + 2.0 * p * ufl.cos(phi + 2.0 * math.pi * k / 3.0) for k in range(3)]
    exact = 0
    taylor = 0
    s3 = 3.0 * detB  # tr(B^3) for traceless B
    for a, coef in zip(alphas, coeffs):
        exact += coef * sum(c ** (a / 2.0) for c in eig)
        f0, _, f2, f3, f4 = _f_and_derivs(m, a)
        # sum_k f(m + b_k), b_k eigenvalues of B: sum b = 0, sum b^2 = s2, sum b^3 = s3, sum b^4 = s2^2/2
        taylor += coef * (3.0 * f0 + f2 * s2 / 2.0 + f3 * s3 / 6.0 + f4 * s2 * s2 / 48.0)
    return ufl.conditional(near, taylor, exact)


def energy_density(F, mu: Sequence[float], alpha: Sequence[float], kappa: float):
    """Strain energy per reference volume (MPa = mJ/mm^3) of a 3x3 deformation gradient F."""
    dev, vol = split_energy(F, mu, alpha, kappa)
    return dev + vol


def split_energy(F, mu: Sequence[float], alpha: Sequence[float], kappa: float):
    """(isochoric, volumetric) energy densities; the caller may integrate them with different quadrature."""
    J = ufl.det(F)
    C = F.T * F
    Cbar = J ** (-2.0 / 3.0) * C
    coeffs = [2.0 * m / a**2 for m, a in zip(mu, alpha)]
    W_iso = principal_sum(Cbar, alpha, coeffs) - 3.0 * sum(coeffs)
    U = kappa / 4.0 * (J**2 - 1.0 - 2.0 * ufl.ln(J))
    return W_iso, U


def cauchy_stress(F, mu: Sequence[float], alpha: Sequence[float], kappa: float):
    """Cauchy stress (MPa) from the energy: sigma = (1/J) dW/dF F^T."""
    Fv = ufl.variable(F)
    W = energy_density(Fv, mu, alpha, kappa)
    P = ufl.diff(W, Fv)
    return P * Fv.T / ufl.det(Fv)


def von_mises(sigma):
    s = ufl.dev(sigma)
    return ufl.sqrt(1.5 * ufl.inner(s, s))
