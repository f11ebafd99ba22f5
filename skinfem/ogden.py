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
from dataclasses import dataclass

import numba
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


@dataclass(frozen=True)
class Ogden:
    """The N-term Ogden law (Abaqus convention) as a :class:`skinfem.materials.IsochoricLaw`."""

    mu: tuple[float, ...]  # MPa
    alpha: tuple[float, ...]

    @property
    def shear_modulus(self) -> float:
        return float(sum(self.mu))

    def energy(self, F):
        return split_energy(F, self.mu, self.alpha, 1.0)[0]

    def uniaxial_nominal_stress(self, stretch: np.ndarray) -> np.ndarray:
        """P = sum 2 mu_i/alpha_i (l^(alpha_i - 1) - l^(-alpha_i/2 - 1)), incompressible."""
        lam = np.asarray(stretch, dtype=float)
        P = np.zeros_like(lam)
        for m, a in zip(self.mu, self.alpha):
            P += 2.0 * m / a * (lam ** (a - 1.0) - lam ** (-a / 2.0 - 1.0))
        return P


def cauchy_stress(F, mu: Sequence[float], alpha: Sequence[float], kappa: float):
    """Cauchy stress (MPa) from the energy: sigma = (1/J) dW/dF F^T."""
    Fv = ufl.variable(F)
    W = energy_density(Fv, mu, alpha, kappa)
    P = ufl.diff(W, Fv)
    return P * Fv.T / ufl.det(Fv)


def von_mises(sigma):
    s = ufl.dev(sigma)
    return ufl.sqrt(1.5 * ufl.inner(s, s))


# -- the same isochoric energy evaluated pointwise (a compiled loop over points), for the material-point path --------
_PAIRS = ((0, 1), (0, 2), (1, 2))


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _expm1_minus_x(y: float, expm1_y: float) -> float:
    """exp(y) - 1 - y without cancellation for small y, given expm1_y = exp(y) - 1."""
    if abs(y) < 1e-3:
        return y * y * (0.5 + y * (1.0 / 6.0 + y * (1.0 / 24.0 + y / 120.0)))
    return expm1_y - y


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _divided_power(x: float, y: float, t: float, p: float) -> float:
    """(x^p - y^p) / (x - y) for positive x, y with t = ln(x/y), and its limit p x^(p-1) as x -> y."""
    if abs(t) < 1e-10:
        return y ** (p - 1.0) * p * (1.0 + 0.5 * (p - 1.0) * t)
    return y ** (p - 1.0) * math.expm1(p * t) / math.expm1(t)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _rotate(a, V, done, p: int, r: int) -> None:
    """One Jacobi rotation in the (p, r) plane at every point not ``done``: a <- G^T a G, V <- V G, with G the
    rotation that zeroes a[p, r]."""
    for q in range(a.shape[0]):
        if done[q]:
            continue
        apr = a[q, p, r]
        if apr == 0.0:
            continue
        theta = (a[q, r, r] - a[q, p, p]) / (2.0 * apr)
        if abs(theta) > 1e150:
            t = 0.5 / theta
        else:
            t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
        c = 1.0 / math.sqrt(t * t + 1.0)
        s = t * c
        for k in range(3):
            akp, akr = a[q, k, p], a[q, k, r]
            a[q, k, p], a[q, k, r] = c * akp - s * akr, s * akp + c * akr
        for k in range(3):
            apk, ark = a[q, p, k], a[q, r, k]
            a[q, p, k], a[q, r, k] = c * apk - s * ark, s * apk + c * ark
        for k in range(3):
            vkp, vkr = V[q, k, p], V[q, k, r]
            V[q, k, p], V[q, k, r] = c * vkp - s * vkr, s * vkp + c * vkr


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _symmetric_eigen(a, lam, V, done) -> None:
    """Eigenvalues lam (n, 3) and eigenvectors (the columns of V (n, 3, 3)) of the symmetric 3x3 matrices a (n, 3, 3),
    diagonalised in place, by cyclic Jacobi rotations (small eigenvalues to full relative accuracy). A point whose
    ``done`` is True on entry is left alone. Each sweep visits every unconverged point before the next: the points'
    rotations are independent, so the processor overlaps their long chains of divisions and square roots (the
    arithmetic of each point is that of a point-by-point loop)."""
    n = a.shape[0]
    for q in range(n):
        for i in range(3):
            for j in range(3):
                V[q, i, j] = 1.0 if i == j else 0.0
    for _ in range(30):
        left = 0
        for q in range(n):
            if done[q]:
                continue
            off = a[q, 0, 1] ** 2 + a[q, 0, 2] ** 2 + a[q, 1, 2] ** 2
            diag = a[q, 0, 0] ** 2 + a[q, 1, 1] ** 2 + a[q, 2, 2] ** 2
            if off <= 1e-36 * diag or off < 1e-300:
                done[q] = True
            else:
                left += 1
        if left == 0:
            break
        for p, r in _PAIRS:
            _rotate(a, V, done, p, r)
    for q in range(n):
        for i in range(3):
            lam[q, i] = a[q, i, i]


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _logarithmic_strains(delta, c, L, ell) -> float:
    """c_a = 1 + delta_a, L_a = ln c_a, ell_a = L_a - mean L; returns mean L."""
    for a in range(3):
        c[a] = 1.0 + delta[a]
        L[a] = math.log1p(delta[a])
    Lm = (L[0] + L[1] + L[2]) / 3.0
    for a in range(3):
        ell[a] = L[a] - Lm
    return Lm


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _second_piola(dW, N, S) -> None:
    """S = 2 sum_a dW/dc_a N_a N_a (the eigenvectors N_a the columns of N)."""
    for i in range(3):
        for j in range(3):
            s = 0.0
            for a in range(3):
                s += 2.0 * dW[a] * N[i, a] * N[j, a]
            S[i, j] = s


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _stress(F, mu, alpha, W, P, D, V) -> None:
    """W, P at every point, and the spectral decomposition C - I = sum_a D_a V_a V_a that the tangent reuses
    (D = NaN where det F <= 0)."""
    n, m = F.shape[0], mu.shape[1]
    M, outside = np.empty((n, 3, 3)), np.empty(n, dtype=np.bool_)
    for q in range(n):
        Fq = F[q]
        J = (Fq[0, 0] * (Fq[1, 1] * Fq[2, 2] - Fq[1, 2] * Fq[2, 1])
             - Fq[0, 1] * (Fq[1, 0] * Fq[2, 2] - Fq[1, 2] * Fq[2, 0])
             + Fq[0, 2] * (Fq[1, 0] * Fq[2, 1] - Fq[1, 1] * Fq[2, 0]))
        outside[q] = not (J > 0.0) or not math.isfinite(J)
        for i in range(3):  # C - I = H + H^T + H^T H, H = F - I
            for j in range(3):
                hh = 0.0
                for k in range(3):
                    hh += (Fq[k, i] - (1.0 if k == i else 0.0)) * (Fq[k, j] - (1.0 if k == j else 0.0))
                M[q, i, j] = Fq[i, j] + Fq[j, i] - (2.0 if i == j else 0.0) + hh
    done = outside.copy()
    _symmetric_eigen(M, D, V, done)
    c, L, ell, E = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    dW, S = np.empty(3), np.empty((3, 3))
    for q in range(n):
        if outside[q]:
            W[q] = np.nan
            P[q, :, :] = np.nan
            D[q, :] = np.nan
            V[q, :, :] = np.nan
            continue
        Fq, N = F[q], V[q]
        _logarithmic_strains(D[q], c, L, ell)
        w = 0.0
        dW[:] = 0.0
        for t in range(m):
            if mu[q, t] == 0.0:
                continue
            e = 0.5 * alpha[q, t]
            k = 2.0 * mu[q, t] / alpha[q, t] ** 2
            for a in range(3):
                E[a] = math.expm1(e * ell[a])
                w += k * _expm1_minus_x(e * ell[a], E[a])
            Em = (E[0] + E[1] + E[2]) / 3.0
            for a in range(3):
                dW[a] += k * e * (E[a] - Em) / c[a]
        W[q] = w
        _second_piola(dW, N, S)
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k2 in range(3):
                    s += Fq[i, k2] * S[k2, j]
                P[q, i, j] = s


@numba.njit(cache=True, error_model="numpy")  # IEEE results (inf, nan), never a Python exception
def _tangent(F, mu, alpha, D, V, A) -> None:
    """A = dP/dF at every point from the decomposition :func:`_stress` left in D, V (NaN where D is)."""
    n, m = F.shape[0], mu.shape[1]
    c, L, ell, E = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    dW, d2W, theta = np.empty(3), np.empty((3, 3)), np.empty(3)
    S, f = np.empty((3, 3)), np.empty((3, 3))
    Q, T, H = np.empty((3, 9)), np.empty((3, 9)), np.empty((3, 9))  # F N_a N_a, sum W_ab Q_a, the pairs' tensors
    for q in range(n):
        if not math.isfinite(D[q, 0]):
            A[q, :, :] = np.nan
            continue
        Fq, N = F[q], V[q]
        Lm = _logarithmic_strains(D[q], c, L, ell)
        dW[:] = 0.0
        d2W[:, :] = 0.0
        theta[:] = 0.0
        for t in range(m):
            if mu[q, t] == 0.0:
                continue
            e = 0.5 * alpha[q, t]
            k = 2.0 * mu[q, t] / alpha[q, t] ** 2
            for a in range(3):
                E[a] = math.expm1(e * ell[a])
            Em = (E[0] + E[1] + E[2]) / 3.0
            for a in range(3):
                dW[a] += k * e * (E[a] - Em) / c[a]
                for b in range(3):
                    off = (1.0 + E[a]) * ((1.0 if a == b else 0.0) - 1.0 / 3.0) - (E[b] - Em) / 3.0
                    d2W[a, b] += k * e * e * off / (c[a] * c[b])
                d2W[a, a] -= k * e * (E[a] - Em) / c[a] ** 2
            scale = math.exp(-e * Lm)
            for p in range(3):
                a, b = _PAIRS[p]
                dd = scale * _divided_power(c[a], c[b], L[a] - L[b], e - 1.0) + (1.0 + Em) / (c[a] * c[b])
                theta[p] += 2.0 * k * e * dd
        _second_piola(dW, N, S)
        for i in range(3):
            for j in range(3):
                fa = 0.0
                for k2 in range(3):
                    fa += Fq[i, k2] * N[k2, j]
                f[i, j] = fa  # f[:, a] = F N_a
        for a in range(3):  # Q_a = F N_a N_a and T_b = sum_a W_ab Q_a, flattened (iJ)
            for i in range(3):
                for j in range(3):
                    Q[a, 3 * i + j] = f[i, a] * N[j, a]
        for b in range(3):
            for r in range(9):
                T[b, r] = 4.0 * (d2W[0, b] * Q[0, r] + d2W[1, b] * Q[1, r] + d2W[2, b] * Q[2, r])
        for p in range(3):
            a, b = _PAIRS[p]
            for i in range(3):
                for j in range(3):
                    H[p, 3 * i + j] = f[i, a] * N[j, b] + f[i, b] * N[j, a]
        for r in range(9):
            i, j = r // 3, r % 3
            for r2 in range(9):
                k2, l2 = r2 // 3, r2 % 3
                s = (T[0, r] * Q[0, r2] + T[1, r] * Q[1, r2] + T[2, r] * Q[2, r2]
                     + theta[0] * H[0, r] * H[0, r2] + theta[1] * H[1, r] * H[1, r2] + theta[2] * H[2, r] * H[2, r2])
                if i == k2:
                    s += S[j, l2]
                A[q, r, r2] = s


def isochoric_stress(F, mu, alpha):
    """Isochoric Ogden energy W (MPa) and first Piola-Kirchhoff stress P = dW/dF (MPa) at n points (F (n, 3, 3);
    mu, alpha (n, m), the m terms of each point's law, a term with mu = 0 absent), with the decomposition
    C - I = sum_a D_a V_a V_a (D (n, 3), eigenvectors the columns of V (n, 3, 3)) that :func:`isochoric_tangent`
    takes; NaN where det F <= 0. See :func:`isochoric_response` for the form."""
    F = np.ascontiguousarray(F, dtype=float).reshape(-1, 3, 3)
    n = F.shape[0]
    W, P, D, V = np.empty(n), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3))
    _stress(F, np.ascontiguousarray(mu, dtype=float), np.ascontiguousarray(alpha, dtype=float), W, P, D, V)
    return W, P, D, V


def isochoric_tangent(F, mu, alpha, D, V):
    """The tangent A = d2W/dF dF (MPa, (n, 9, 9), A[(i, J), (k, L)] = dP_iJ/dF_kL) at the points and decomposition
    that :func:`isochoric_stress` returned; NaN where D is."""
    F = np.ascontiguousarray(F, dtype=float).reshape(-1, 3, 3)
    A = np.empty((F.shape[0], 9, 9))
    _tangent(F, np.ascontiguousarray(mu, dtype=float), np.ascontiguousarray(alpha, dtype=float), D, V, A)
    return A


def isochoric_response(F, mu, alpha):
    """Isochoric Ogden energy W (MPa), first Piola-Kirchhoff stress P = dW/dF (MPa) and tangent A = d2W/dF dF (MPa)
    at n points: F (n, 3, 3); mu, alpha (n, m), the m terms of each point's law (a term with mu = 0 is absent).

    Spectral form on C = F^T F = sum c_a N_a N_a, written in the logarithmic isochoric strains
    l_a = ln c_a - mean_b ln c_b (so that small strains lose no digits):
    W = sum_i k_i sum_a (exp(e_i l_a) - 1 - e_i l_a), k_i = 2 mu_i/alpha_i^2, e_i = alpha_i/2 (sum_a l_a = 0).
    S = 2 sum_a W_a N_a N_a; dS/dC from W_ab and the divided differences 2 (W_a - W_b)/(c_a - c_b), taken in closed
    form so that coincident eigenvalues need no special branch. Returns (W (n,), P (n, 3, 3), A (n, 9, 9)) with
    A[(i, J), (k, L)] = dP_iJ/dF_kL; NaN where det F <= 0 (outside the energy's domain)."""
    W, P, D, V = isochoric_stress(F, mu, alpha)
    return W, P, isochoric_tangent(F, mu, alpha, D, V)
