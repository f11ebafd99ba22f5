"""Implicit dynamics: an undamped elastic column in free vibration (uniaxial strain, its first axial mode).

Newmark average acceleration must keep the total energy within 0.1 % over 100 periods, and the first period must
match the analytic T = 4 L / c, c = sqrt((kappa + 4 mu/3) / rho), within 1 %."""

from __future__ import annotations

import math

import dolfinx
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from skinfem import ogden
from skinfem.kinematics import Kinematics
from skinfem.materials import small_strain_stress
from skinfem.newmark import GeneralizedAlpha, parameters
from skinfem.stepping import TimeControl

MU, ALPHA, KAPPA, RHO = 0.0226, 3.2876, 20 * 0.0226, 1.1e-9  # the paper's dermis (MPa, t/mm^3)
L, W = 1.0, 0.125  # column height and width (mm)


def column(scheme: str, rho_inf: float, periods: float, steps_per_period: int, damping_per_s: float = 0.0,
           stiffness_damping_s: float = 0.0):
    msh = dolfinx.mesh.create_rectangle(MPI.COMM_SELF, [[0, 0], [W, L]], [1, 16], dolfinx.mesh.CellType.triangle)
    V = dolfinx.fem.functionspace(msh, ("Lagrange", 2, (2,)))
    u = dolfinx.fem.Function(V)
    kin = Kinematics("plane-strain", ufl.SpatialCoordinate(msh))

    def energy(w):
        Wi, U = ogden.split_energy(kin.F(w), [MU], [ALPHA], KAPPA)
        return (Wi + U) * ufl.dx(metadata={"quadrature_degree": 4})

    def mass(a, v):
        return RHO * ufl.inner(a, v) * ufl.dx(metadata={"quadrature_degree": 4})

    fdim = msh.topology.dim - 1
    bottom = dolfinx.mesh.locate_entities_boundary(msh, fdim, lambda x: np.isclose(x[1], 0.0))
    sides = dolfinx.mesh.locate_entities_boundary(msh, fdim, lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], W))
    bcs = [dolfinx.fem.dirichletbc(np.zeros(2), dolfinx.fem.locate_dofs_topological(V, fdim, bottom), V),
           dolfinx.fem.dirichletbc(0.0, dolfinx.fem.locate_dofs_topological(V.sub(0), fdim, sides), V.sub(0))]
    amp = 1e-4 * L

    def damping(v, dv):  # Rayleigh: a M + b K0, K0 the small-strain stiffness (skinfem.problem's terms)
        sigma = small_strain_stress(kin.small_strain(v), MU, KAPPA)
        stiffness = ufl.inner(sigma, kin.small_strain(dv)) * ufl.dx(metadata={"quadrature_degree": 4})
        return damping_per_s * mass(v, dv) + stiffness_damping_s * stiffness
    stepper = GeneralizedAlpha(u, energy, mass, bcs, lambda t: None, scheme=scheme, rho_inf=rho_inf,
                               damping=damping if damping_per_s or stiffness_damping_s else None)
    stepper.u_n.interpolate(lambda x: np.vstack([0 * x[0], amp * np.sin(0.5 * math.pi * x[1] / L)]))
    u.x.array[:] = stepper.u_n.x.array
    stepper.initialize_acceleration()
    c = math.sqrt((KAPPA + 4 * MU / 3) / RHO)
    T = 4 * L / c
    top = np.flatnonzero(np.isclose(V.tabulate_dof_coordinates()[:, 1], L))[0] * 2 + 1
    e_form = dolfinx.fem.form(energy(stepper.u_n))
    total = lambda: dolfinx.fem.assemble_scalar(e_form) + dolfinx.fem.assemble_scalar(stepper.kinetic_form)
    E0 = total()
    trace, energies = [(0.0, u.x.array[top])], []

    def on_step(info):
        trace.append((info.time, stepper.u_n.x.array[top]))
        energies.append(total() + stepper.damping_dissipation)

    dt = T / steps_per_period
    stepper.run(TimeControl(end=periods * T, dt_initial=dt, dt_min=dt / 8, dt_max=dt, grow=1.0), on_step)
    column.mechanical = (total() / E0, stepper.damping_dissipation / E0)
    return T, np.array(trace), np.array(energies) / E0 - 1.0


def first_period(trace: np.ndarray) -> float:
    """Time between the first and third zero crossings of the top displacement (linear interpolation)."""
    t, y = trace[:, 0], trace[:, 1]
    s = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    cross = t[s] - y[s] * (t[s + 1] - t[s]) / (y[s + 1] - y[s])
    return cross[2] - cross[0]


def test_newmark_conserves_energy_and_period():
    T, trace, drift = column("newmark", 1.0, periods=100, steps_per_period=40)
    assert np.abs(drift).max() < 1e-3
    assert first_period(trace) == pytest.approx(T, rel=0.01)


def test_generalized_alpha_parameters_and_damping():
    p = parameters("generalized-alpha", 1.0)
    assert (p["am"], p["af"], p["beta"], p["gamma"]) == pytest.approx((0.5, 0.5, 0.25, 0.5))
    p = parameters("generalized-alpha", 0.0)
    assert p["gamma"] == pytest.approx(0.5 - p["am"] + p["af"]) and p["beta"] == pytest.approx(1.0)
    # rho_inf = 0 damps an under-resolved mode (4 steps a period) strongly; Newmark keeps its energy
    _, _, drift = column("generalized-alpha", 0.0, periods=5, steps_per_period=4)
    assert drift[-1] < -0.5
    _, _, drift = column("newmark", 1.0, periods=5, steps_per_period=4)
    assert abs(drift[-1]) < 1e-3


def test_rayleigh_mass_damping_decay_and_balance():
    """Mass-proportional damping C = a M: the mode's energy decays as exp(-a t) (light damping), and the stepper's
    damping dissipation closes the balance: strain + kinetic + dissipated = initial energy (Newmark, 0.1 %)."""
    T = 4 * L / math.sqrt((KAPPA + 4 * MU / 3) / RHO)
    a = 0.1 / T  # 10 % of the energy per period... e^-0.1
    _, _, balance = column("newmark", 1.0, periods=10, steps_per_period=40, damping_per_s=a)
    assert np.abs(balance).max() < 1e-3
    remaining, dissipated = column.mechanical
    assert remaining == pytest.approx(math.exp(-a * 10 * T), rel=0.02)
    assert dissipated > 0.5


def test_rayleigh_stiffness_damping_decay_and_balance():
    """Stiffness-proportional damping C = b K0 (K0 the small-strain stiffness, written linearly in the velocity by
    Kinematics.small_strain): a mode of frequency w is damped at the ratio b w / 2, so the first mode's energy decays
    as exp(-b w^2 t) (light damping), and the dissipation closes the balance (Newmark, 0.1 %)."""
    T = 4 * L / math.sqrt((KAPPA + 4 * MU / 3) / RHO)
    w = 2 * math.pi / T
    b = 0.05 / (w**2 * T)  # 5 % of the energy per period
    _, _, balance = column("newmark", 1.0, periods=10, steps_per_period=40, stiffness_damping_s=b)
    assert np.abs(balance).max() < 1e-3
    remaining, dissipated = column.mechanical
    assert remaining == pytest.approx(math.exp(-b * w**2 * 10 * T), rel=0.02)
    assert dissipated > 0.3
