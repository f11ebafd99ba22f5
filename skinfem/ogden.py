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

import numpy as np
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
    return W_iso, volumetric_energy(F, kappa)


def volumetric_energy(F, kappa: float):
    """U(J) = kappa/4 (J^2 - 1 - 2 ln J) per reference volume (MPa)."""
    J = ufl.det(F)
    return kappa / 4.0 * (J**2 - 1.0 - 2.0 * ufl.ln(J))


def cauchy_stress(F, mu: Sequence[float], alpha: Sequence[float], kappa: float):
    """Cauchy stress (MPa) from the energy: sigma = (1/J) dW/dF F^T."""
    Fv = ufl.variable(F)
    W = energy_density(Fv, mu, alpha, kappa)
    P = ufl.diff(W, Fv)
    return P * Fv.T / ufl.det(Fv)


def von_mises(sigma):
    s = ufl.dev(sigma)
    return ufl.sqrt(1.5 * ufl.inner(s, s))


# -- the same isochoric energy evaluated pointwise (numpy), for the material-point path ------------------------------
def _divided_power(x, y, p):
    """(x^p - y^p) / (x - y) for positive x, y, with its limit p x^(p-1) as x -> y (no cancellation)."""
    t = np.log(x / y)
    small = np.abs(t) < 1e-10
    ts = np.where(small, 1.0, t)
    ratio = np.where(small, p * (1.0 + 0.5 * (p - 1.0) * t), np.expm1(p * ts) / np.expm1(ts))
    return y ** (p - 1.0) * ratio


_PAIRS = ((0, 1), (0, 2), (1, 2))


def _expm1_minus_x(y):
    """exp(y) - 1 - y without cancellation for small y."""
    small = np.abs(y) < 1e-3
    series = y * y * (0.5 + y * (1.0 / 6.0 + y * (1.0 / 24.0 + y / 120.0)))
    return np.where(small, series, np.expm1(y) - y)


def isochoric_response(F, mu, alpha):
    """Isochoric Ogden energy W (MPa), first Piola-Kirchhoff stress P = dW/dF (MPa) and tangent A = d2W/dF dF (MPa)
    at n points: F (n, 3, 3); mu, alpha (n, m), the m terms of each point's law (a term with mu = 0 is absent).

    Spectral form on C = F^T F = sum c_a N_a N_a, written in the logarithmic isochoric strains
    l_a = ln c_a - mean_b ln c_b (so that small strains lose no digits): W = sum_i k_i sum_a (exp(e_i l_a) - 1 - e_i l_a),
    k_i = 2 mu_i/alpha_i^2, e_i = alpha_i/2 (sum_a l_a = 0). S = 2 sum_a W_a N_a N_a; dS/dC from W_ab and the
    divided differences 2 (W_a - W_b)/(c_a - c_b), taken in closed form so that coincident eigenvalues need no
    special branch. Returns (W (n,), P (n, 3, 3), A (n, 9, 9)) with A[(i, J), (k, L)] = dP_iJ/dF_kL; NaN where
    det F <= 0 (outside the energy's domain)."""
    n = F.shape[0]
    J = np.linalg.det(F) if n else np.zeros(0)
    ok = np.isfinite(J) & (J > 0.0)
    Fs = np.where(ok[:, None, None], F, np.eye(3))
    H = Fs - np.eye(3)
    Ht = np.swapaxes(H, 1, 2)
    delta, N = np.linalg.eigh(H + Ht + Ht @ H)  # eigenpairs of C - I
    c = 1.0 + delta
    L = np.log1p(delta)
    Lm = L.mean(axis=1)
    ell = L - Lm[:, None]
    inv_cc = 1.0 / (c[:, :, None] * c[:, None, :])
    W = np.zeros(n)
    dW = np.zeros((n, 3))  # W_a = dW/dc_a
    d2W = np.zeros((n, 3, 3))  # W_ab
    theta = np.zeros((n, 3))  # 2 (W_a - W_b)/(c_a - c_b) for the pairs _PAIRS
    for mu_i, a_i in zip(np.asarray(mu, float).T, np.asarray(alpha, float).T):
        e = a_i / 2.0
        k = np.where(mu_i == 0.0, 0.0, 2.0 * mu_i / np.where(mu_i == 0.0, 1.0, a_i) ** 2)
        y = e[:, None] * ell
        E = np.expm1(y)
        Em = E.mean(axis=1)
        ke = (k * e)[:, None]
        W += k * _expm1_minus_x(y).sum(axis=1)
        dW += ke * (E - Em[:, None]) / c
        off = (1.0 + E[:, :, None]) * (np.eye(3) - 1.0 / 3.0) - (E[:, None, :] - Em[:, None, None]) / 3.0
        d2W += (k * e * e)[:, None, None] * off * inv_cc
        d2W -= np.eye(3) * (ke * (E - Em[:, None]) / c**2)[:, :, None]
        scale = np.exp(-e * Lm)
        for p, (a, b) in enumerate(_PAIRS):
            dd = scale * _divided_power(c[:, a], c[:, b], e - 1.0) + (1.0 + Em) / (c[:, a] * c[:, b])
            theta[:, p] += 2.0 * k * e * dd
    Nt = np.swapaxes(N, 1, 2)
    S = (N * (2.0 * dW)[:, None, :]) @ Nt
    P = Fs @ S
    ft = np.swapaxes(Fs @ N, 1, 2)  # ft[:, a] = F N_a
    Q = (ft[:, :, :, None] * Nt[:, :, None, :]).reshape(n, 3, 9)  # F (N_a N_a), flattened (i, J)
    A = 4.0 * (np.swapaxes(Q, 1, 2) @ (d2W @ Q))
    for p, (a, b) in enumerate(_PAIRS):
        Hab = (ft[:, a, :, None] * Nt[:, b, None, :] + ft[:, b, :, None] * Nt[:, a, None, :]).reshape(n, 9)
        A += theta[:, p, None, None] * Hab[:, :, None] * Hab[:, None, :]
    A = A.reshape(n, 3, 3, 3, 3)
    for i in range(3):
        A[:, i, :, i, :] += S
    bad = ~ok
    W[bad], P[bad], A[bad] = np.nan, np.nan, np.nan
    return W, P, A.reshape(n, 9, 9)
