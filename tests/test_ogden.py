"""Ogden energy against closed forms: homogeneous deformations evaluated pointwise from the UFL expressions."""

from __future__ import annotations

import dolfinx
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from skinfem import ogden
from skinfem.scene import _paper_layers

LAYERS = _paper_layers()
TWO_TERM = dict(mu=[0.3, -0.05], alpha=[4.0, -2.5], kappa=10.0)  # a 2-term law with a negative-alpha term

_mesh = dolfinx.mesh.create_unit_cube(MPI.COMM_SELF, 1, 1, 1)
_Fc = dolfinx.fem.Constant(_mesh, np.eye(3))
_cache: dict = {}


def _evaluate(F: np.ndarray, mu, alpha, kappa, what: str) -> np.ndarray:
    """Evaluate the Cauchy stress (3x3) or the tangent dP/dF (3x3x3x3) at the deformation gradient F."""
    key = (tuple(mu), tuple(alpha), kappa, what)
    if key not in _cache:
        Fv = ufl.variable(_Fc)
        if what == "sigma":
            e = ogden.cauchy_stress(Fv, mu, alpha, kappa)
        else:
            P = ufl.diff(ogden.energy_density(Fv, mu, alpha, kappa), Fv)
            e = ufl.diff(P, Fv)
        _cache[key] = dolfinx.fem.Expression(e, np.array([[0.25, 0.25, 0.25]]))
    _Fc.value[:] = F
    shape = (3, 3) if what == "sigma" else (3, 3, 3, 3)
    return _cache[key].eval(_mesh, np.array([0], dtype=np.int32)).reshape(shape)


def principal_cauchy(stretches, mu, alpha, kappa) -> np.ndarray:
    """Closed form: sigma_i = 1/J sum_p 2 mu_p/alpha_p (lb_i^a_p - 1/3 sum_k lb_k^a_p) + kappa/2 (J - 1/J)."""
    lam = np.asarray(stretches, dtype=float)
    J = lam.prod()
    lb = lam * J ** (-1.0 / 3.0)
    s = np.zeros(3)
    for m, a in zip(mu, alpha):
        s += 2.0 * m / a * (lb**a - (lb**a).sum() / 3.0)
    return s / J + kappa / 2.0 * (J - 1.0 / J)


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("layer", LAYERS, ids=lambda L: L.name)
@pytest.mark.parametrize("lam", [0.7, 0.95, 1.02, 1.3, 1.8])
def test_incompressible_uniaxial_and_equibiaxial(layer, lam):
    """Isochoric uniaxial / equibiaxial stretch: sigma_11 - sigma_22 equals the incompressible closed form
    (2 mu/alpha)(lam^alpha - lam^(-alpha/2)), resp. (2 mu/alpha)(lam^alpha - lam^(-2 alpha)), to 1e-8."""
    mu, a, k = layer.mu_MPa, layer.alpha, layer.bulk_modulus
    s = _evaluate(np.diag([lam, lam**-0.5, lam**-0.5]), mu, a, k, "sigma")
    exact = 2.0 * mu[0] / a[0] * (lam ** a[0] - lam ** (-a[0] / 2.0))
    assert s[0, 0] - s[1, 1] == pytest.approx(exact, rel=1e-8)
    assert s[1, 1] == pytest.approx(s[2, 2], rel=1e-10, abs=1e-12)
    s = _evaluate(np.diag([lam, lam, lam**-2.0]), mu, a, k, "sigma")
    exact = 2.0 * mu[0] / a[0] * (lam ** a[0] - lam ** (-2.0 * a[0]))
    assert s[0, 0] - s[2, 2] == pytest.approx(exact, rel=1e-8)


@pytest.mark.parametrize("law", ["epidermis", "dermis", "two-term"])
@pytest.mark.parametrize("stretches", [(1.2, 0.9, 0.85), (1.1, 1.1, 0.8), (0.6, 1.3, 1.3), (1.5, 1.0, 1.0),
                                       (1.0 + 1e-5, 1.0, 1.0 - 2e-5)])
def test_compressible_principal_stresses_any_orientation(law, stretches):
    """F = Q diag(l) R^T (rotated, compressible, distinct / double / nearly equal stretches): the Cauchy stress is
    Q diag(sigma_i) Q^T with the closed-form principal stresses."""
    if law == "two-term":
        mu, a, k = TWO_TERM["mu"], TWO_TERM["alpha"], TWO_TERM["kappa"]
    else:
        L = next(x for x in LAYERS if x.name == law)
        mu, a, k = L.mu_MPa, L.alpha, L.bulk_modulus
    Q, R = _rotation(1), _rotation(2)
    s = _evaluate(Q @ np.diag(stretches) @ R.T, mu, a, k, "sigma")
    exact = Q @ np.diag(principal_cauchy(stretches, mu, a, k)) @ Q.T
    scale = max(np.abs(exact).max(), sum(abs(m) for m in mu) * 1e-4)
    assert np.abs(s - exact).max() <= 1e-8 * scale


@pytest.mark.parametrize("layer", LAYERS, ids=lambda L: L.name)
def test_identity_zero_stress_and_small_strain_tangent(layer):
    """At F = I: stress exactly zero, no NaN, and dP/dF equals the linear elastic tangent
    kappa d_ij d_kl + mu (d_ik d_jl + d_il d_jk - 2/3 d_ij d_kl)."""
    mu, a, k = layer.mu_MPa, layer.alpha, layer.bulk_modulus
    s = _evaluate(np.eye(3), mu, a, k, "sigma")
    assert np.all(np.isfinite(s)) and np.abs(s).max() < 1e-13 * layer.shear_modulus
    A = _evaluate(np.eye(3), mu, a, k, "tangent")
    d = np.eye(3)
    G = layer.shear_modulus
    exact = (k * np.einsum("ij,kl->ijkl", d, d)
             + G * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
                    - 2.0 / 3.0 * np.einsum("ij,kl->ijkl", d, d)))
    assert np.all(np.isfinite(A))
    assert np.abs(A - exact).max() < 1e-9 * k


def test_tangent_continuous_across_the_taylor_switch():
    """Just inside and just outside the near-coincident (Taylor) branch, the tangents agree: no jump."""
    L = LAYERS[0]
    x = np.sqrt(ogden.TAYLOR_TOL / 8.0)  # stretches (1+x, 1, 1-x) put tr(dev C_bar^2) at the switch
    A = [_evaluate(np.diag([1 + f * x, 1, 1 - f * x]), L.mu_MPa, L.alpha, L.bulk_modulus, "tangent")
         for f in (1 - 1e-3, 1 + 1e-3)]
    assert np.abs(A[0] - A[1]).max() < 1e-6 * L.bulk_modulus


# -- the pointwise (numpy, spectral) evaluation of the isochoric energy: skinfem.material_points ------------------
def _pointwise(F: np.ndarray, mu, alpha):
    W, P, A = ogden.isochoric_response(F[None], np.array([mu]), np.array([alpha]))
    return W[0], P[0], A[0].reshape(3, 3, 3, 3)


def _fd_tangent(F: np.ndarray, mu, alpha, h: float = 1e-6) -> np.ndarray:
    """dP/dF by central differences of the pointwise P (an oracle independent of the closed-form tangent)."""
    A = np.zeros((3, 3, 3, 3))
    for k in range(3):
        for m in range(3):
            d = np.zeros((3, 3))
            d[k, m] = h
            A[:, :, k, m] = (_pointwise(F + d, mu, alpha)[1] - _pointwise(F - d, mu, alpha)[1]) / (2 * h)
    return A


@pytest.mark.parametrize("law", ["epidermis", "two-term"])
@pytest.mark.parametrize("stretches", [(1.2, 0.9, 0.85), (0.6, 1.3, 1.3), (1.5, 1.0, 1.0),
                                       (1.0 + 1e-5, 1.0, 1.0 - 2e-5), (1.0, 1.0, 1.0)])
def test_pointwise_response_matches_the_closed_form(law, stretches):
    """The spectral numpy evaluation: its Cauchy stress (with the volumetric part added) equals the closed-form
    principal stresses, rotated; its tangent equals central differences of its own stress (1e-6), also where
    stretches coincide."""
    if law == "two-term":
        mu, a, k = TWO_TERM["mu"], TWO_TERM["alpha"], TWO_TERM["kappa"]
    else:
        mu, a, k = LAYERS[0].mu_MPa, LAYERS[0].alpha, LAYERS[0].bulk_modulus
    Q, R = _rotation(3), _rotation(4)
    F = Q @ np.diag(stretches) @ R.T
    _, P, A = _pointwise(F, mu, a)
    J = np.linalg.det(F)
    sigma = P @ F.T / J + k / 2.0 * (J - 1.0 / J) * np.eye(3)
    exact = Q @ np.diag(principal_cauchy(stretches, mu, a, k)) @ Q.T
    scale = max(np.abs(exact).max(), sum(abs(m) for m in mu) * 1e-4)
    assert np.abs(sigma - exact).max() <= 1e-8 * scale
    fd = _fd_tangent(F, mu, a)
    assert np.abs(A - fd).max() <= 1e-6 * np.abs(fd).max()


def test_pointwise_energy_agrees_with_the_symbolic_one_to_roundoff():
    """Energy, stress and tangent of the two paths at random deformations (1e-12 of their scale), and the small-
    strain energy mu |dev eps|^2 kept to 1e-6 at a strain of 1e-10 (no cancellation)."""
    L = LAYERS[1]
    mu, a = L.mu_MPa, L.alpha
    Fv = ufl.variable(_Fc)
    W_iso = ogden.split_energy(Fv, mu, a, 1.0)[0]
    P = ufl.diff(W_iso, Fv)
    exprs = [dolfinx.fem.Expression(e, np.array([[0.25, 0.25, 0.25]])) for e in (W_iso, P, ufl.diff(P, Fv))]
    rng = np.random.default_rng(5)
    for _ in range(5):
        F = np.eye(3) + 0.3 * rng.normal(size=(3, 3))
        _Fc.value[:] = F
        ref = [e.eval(_mesh, np.array([0], dtype=np.int32)).ravel() for e in exprs]
        got = [np.ravel(x) for x in _pointwise(F, mu, a)]
        for r, g in zip(ref, got):
            assert np.abs(r - g).max() <= 1e-12 * max(np.abs(r).max(), L.shear_modulus)
    G = 1e-10 * rng.normal(size=(3, 3))
    e = 0.5 * (G + G.T)
    dev = e - np.trace(e) / 3.0 * np.eye(3)
    assert _pointwise(np.eye(3) + G, mu, a)[0] == pytest.approx(L.shear_modulus * np.sum(dev * dev), rel=1e-6)


def test_pointwise_response_is_nan_outside_the_domain():
    """det F <= 0: NaN (reported to SNES as a domain error), not a finite energy of the mirrored state."""
    W, P, A = ogden.isochoric_response(np.diag([1.0, 1.0, -0.5])[None], np.array([[1.0]]), np.array([[2.0]]))
    assert np.isnan(W[0]) and np.isnan(P).all() and np.isnan(A).all()


def test_pointwise_response_of_an_unrepresentable_stretch_is_nan_not_an_exception():
    """det F = 1 but C's smallest eigenvalue underflows to 0 (a cell crushed flat): the compiled loop must give
    non-finite values, which the solver treats as outside the domain, not raise (a ZeroDivisionError inside the
    SNES residual ended a deep run with an internal error)."""
    F = np.diag([1e-170, 1e85, 1e85]).reshape(1, 3, 3)
    W, P, A = ogden.isochoric_response(F, np.array([[0.1]]), np.array([[3.0]]))
    assert not (np.isfinite(W).all() and np.isfinite(P).all() and np.isfinite(A).all())


def test_a_point_answers_the_same_alone_or_among_others():
    """The eigen-decomposition sweeps all points together: a point's W, P and tangent must be those of the point
    evaluated alone, to the bit, whatever its neighbours (converged sooner or later, outside the domain, NaN)."""
    rng = np.random.default_rng(7)
    F = np.concatenate([np.eye(3) + s * rng.normal(size=(20, 3, 3)) for s in (0.0, 1e-9, 1e-3, 0.3)])
    F[[3, 17, 40]] = np.nan
    F[[5, 60], 0, :] = 0.0  # det F = 0
    F[[8, 70]] = np.diag([1.0, 1.0, -0.5])  # det F < 0
    mu, alpha = np.tile([0.1, 0.02], (len(F), 1)), np.tile([9.0, -2.0], (len(F), 1))
    together = ogden.isochoric_response(F, mu, alpha)
    for q in range(len(F)):
        alone = ogden.isochoric_response(F[q:q + 1], mu[q:q + 1], alpha[q:q + 1])
        for a, b in zip(together, alone):
            np.testing.assert_array_equal(a[q:q + 1], b)


def test_symbolic_tangent_is_wrong_where_two_stretches_coincide():
    """Documents why the pointwise path is the default: at an exactly axisymmetric stretch (l, l, l3) the clamped
    arccos of the closed form leaves its tangent wrong (its stress is right); the pointwise tangent is not."""
    L = LAYERS[1]
    F = np.diag([1.2, 1.2, 0.8])
    fd = _fd_tangent(F, L.mu_MPa, L.alpha)
    _Fc.value[:] = F
    Fv = ufl.variable(_Fc)
    P = ufl.diff(ogden.split_energy(Fv, L.mu_MPa, L.alpha, 1.0)[0], Fv)
    A_sym = dolfinx.fem.Expression(ufl.diff(P, Fv), np.array([[0.25, 0.25, 0.25]])).eval(
        _mesh, np.array([0], dtype=np.int32)).reshape(3, 3, 3, 3)
    assert np.abs(_pointwise(F, L.mu_MPa, L.alpha)[2] - fd).max() <= 1e-6 * np.abs(fd).max()
    assert np.abs(A_sym - fd).max() > 0.01 * np.abs(fd).max()  # 2.4 % here
