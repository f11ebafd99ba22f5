"""Implicit dynamics: Newmark average acceleration and Chung-Hulbert generalized-alpha on the same energy.

Residual at the alpha-levels: M a_{n+1-am} + dPi(u_{n+1-af}) = 0 with
u_{n+1-af} = (1-af) u_{n+1} + af u_n, a_{n+1-am} = (1-am) a_{n+1} + am a_n and the Newmark updates
a_{n+1} = (u_{n+1} - u_n - dt v_n)/(beta dt^2) - (1/(2 beta) - 1) a_n,
v_{n+1} = v_n + dt((1-gamma) a_n + gamma a_{n+1}).
Generalized-alpha with spectral radius rho_inf: am = (2 rho - 1)/(rho + 1), af = rho/(rho + 1),
gamma = 1/2 - am + af, beta = (1 - am + af)^2/4 (second order, unconditionally stable, high modes damped).
Newmark: am = af = 0, beta = 1/4, gamma = 1/2 (no numerical dissipation). The loading is evaluated at
t_{n+1-af}, and so are the reported forces: that is where the balance of momentum holds.
"""

from __future__ import annotations

import dolfinx
import numpy as np
import ufl

from .assembly import assemble_matrix, assemble_scalar, assemble_vector, compile_form
from .solver import NonlinearSolver, SolverError
from .stepping import Stepper


def parameters(scheme: str, rho_inf: float = 1.0) -> dict[str, float]:
    if scheme == "newmark":
        return dict(am=0.0, af=0.0, beta=0.25, gamma=0.5)
    if scheme == "generalized-alpha":
        am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
        af = rho_inf / (rho_inf + 1.0)
        return dict(am=am, af=af, gamma=0.5 - am + af, beta=0.25 * (1.0 - am + af) ** 2)
    raise ValueError(f"scheme = {scheme!r}: allowed 'newmark' or 'generalized-alpha'")


# Newmark's relations, written once for every kind of value they are used on: UFL expressions (the residual),
# numpy arrays of dofs (the update) and floats (the needle's own dynamics, skinfem.impact).
def acceleration(u, u_n, v_n, a_n, dt, beta):
    """a_{n+1} from the end-of-step displacement u."""
    return (u - u_n - dt * v_n) / (beta * dt * dt) - (1.0 / (2.0 * beta) - 1.0) * a_n


def velocity(v_n, a_n, a, dt, gamma):
    """v_{n+1} from the end-of-step acceleration a."""
    return v_n + dt * ((1.0 - gamma) * a_n + gamma * a)


def predictor(u_n, v_n, a_n, dt, beta):
    """The end-of-step displacement for a_{n+1} = 0: u_n + dt v_n + (1/2 - beta) dt^2 a_n."""
    return u_n + dt * v_n + (0.5 - beta) * dt * dt * a_n


def alpha_level(x, x_n, alpha):
    """(1 - alpha) x_{n+1} + alpha x_n."""
    return (1.0 - alpha) * x + alpha * x_n


class GeneralizedAlpha(Stepper):
    """``energy(w)`` potential energy form of a displacement expression, ``mass(a, v)`` the mass form,
    ``set_time(t)`` moves the loading to time t. ``self.u_alpha`` is the displacement at the alpha-level.
    ``work(w, v)`` and ``history(u)`` as for :class:`skinfem.quasistatic.QuasiStatic` (both at the alpha-level).
    ``damping(v, dv)``: a viscous damping form (Rayleigh), acting with the alpha-level velocity; the energy it
    dissipates is summed in ``damping_dissipation`` (mJ, trapezoidal: exact for Newmark on a linear system).
    ``momentum(v)``: a linear form of the velocity reported as ``momentum()`` (the skin's axial momentum)."""

    def __init__(self, u: dolfinx.fem.Function, energy, mass, bcs, set_time, scheme: str = "newmark",
                 rho_inf: float = 1.0, solver_options: dict | None = None, work=None, history=None,
                 damping=None, momentum=None, **kw):
        V = u.function_space
        p = parameters(scheme, rho_inf)
        self.am, self.af, self.beta, self.gamma = p["am"], p["af"], p["beta"], p["gamma"]
        self.u, self.set_time, self.history = u, set_time, history
        self._energy, self._mass, self._work = energy, mass, work
        self.u_n = dolfinx.fem.Function(V, name="u_n")
        self.v_n = dolfinx.fem.Function(V, name="velocity")
        self.a_n = dolfinx.fem.Function(V, name="acceleration")
        msh = V.mesh
        self.dt = dolfinx.fem.Constant(msh, 1.0)
        dt = self.dt
        a_new = acceleration(u, self.u_n, self.v_n, self.a_n, dt, self.beta)
        self.u_alpha = alpha_level(u, self.u_n, self.af)
        a_alpha = alpha_level(a_new, self.a_n, self.am)
        v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
        F = mass(a_alpha, v) + (1.0 / (1.0 - self.af)) * ufl.derivative(energy(self.u_alpha), u, v)
        if work is not None and (extra := work(self.u_alpha, v)) is not None:
            F = F + extra
        self.damping_dissipation = 0.0
        self._damp_form = None
        v_new = velocity(self.v_n, self.a_n, a_new, dt, self.gamma)
        if damping is not None and (C := damping(alpha_level(v_new, self.v_n, self.af), v)) is not None:
            F = F + C
            self.v_mid = dolfinx.fem.Function(V)
            self._damp_form = compile_form(damping(self.v_mid, self.v_mid))
        self.solver = NonlinearSolver(F, ufl.derivative(F, u, du), u, bcs, solver_options, **kw)
        self.kinetic_form = compile_form(0.5 * mass(self.v_n, self.v_n))
        self._momentum = compile_form(momentum(self.v_n)) if momentum is not None else None
        self._end_energy = compile_form(energy(u))
        self.u_alpha_out = dolfinx.fem.Function(V, name="displacement_alpha")
        self._u_alpha_trial = dolfinx.fem.Function(V, name="displacement_alpha_trial")
        self._saved = [f.x.array.copy() for f in (u, self.u_n, self.v_n, self.a_n)]

    def initialize_acceleration(self) -> None:
        """Set a_n from the balance M a_n = -dPi(u_n) (a_n = 0 on Dirichlet dofs), for a start out of equilibrium."""
        import dolfinx.fem.petsc
        from petsc4py import PETSc

        V = self.u.function_space
        v, da = ufl.TestFunction(V), ufl.TrialFunction(V)
        mass = compile_form(self._mass(da, v))
        M = assemble_matrix(dolfinx.fem.petsc.create_matrix(mass), mass, self.solver.bcs)
        f = ufl.derivative(self._energy(self.u_n), self.u_n, v)
        if self._work is not None and (extra := self._work(self.u_n, v)) is not None:
            f = f + extra
        rhs = compile_form(-f)
        b = assemble_vector(dolfinx.fem.petsc.create_vector(rhs), rhs)
        dolfinx.fem.petsc.set_bc(b, self.solver.bcs, alpha=0.0)
        ksp = PETSc.KSP().create(V.mesh.comm)
        ksp.setOperators(M)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.solve(b, self.a_n.x.petsc_vec)
        self.a_n.x.scatter_forward()
        for obj in (ksp, M, b):
            obj.destroy()

    def momentum(self) -> float:
        """The ``momentum(v)`` form at the last accepted velocity (0 without one)."""
        if self._momentum is None:
            return 0.0
        return assemble_scalar(self._momentum)

    def trial_balanced(self):
        """The trial step's alpha-level displacement (1 - af) u + af u_n."""
        self._u_alpha_trial.x.array[:] = alpha_level(self.u.x.array, self.u_n.x.array, self.af)
        return self._u_alpha_trial

    def state(self) -> dict:
        fields = {name: f.copy() for name, f in (("u", self.u), ("u_n", self.u_n), ("v_n", self.v_n),
                                                          ("a_n", self.a_n), ("u_alpha_out", self.u_alpha_out))}
        return {**fields, "damping_dissipation": self.damping_dissipation}

    def load_state(self, state: dict) -> None:
        for name, f in (("u", self.u), ("u_n", self.u_n), ("v_n", self.v_n), ("a_n", self.a_n),
                        ("u_alpha_out", self.u_alpha_out)):
            f.x.array[:] = state[name].x.array
        self.damping_dissipation = float(state["damping_dissipation"])
        self.save()

    def close(self) -> None:
        self.solver.destroy()

    def save(self):
        for s, f in zip(self._saved, (self.u, self.u_n, self.v_n, self.a_n)):
            s[:] = f.x.array

    def restore(self):
        for s, f in zip(self._saved, (self.u, self.u_n, self.v_n, self.a_n)):
            f.x.array[:] = s

    def predict(self, t, dt):
        self.dt.value = dt
        # Newmark predictor with a_{n+1} = 0: u = u_n + dt v_n + (1/2 - beta) dt^2 a_n. (The constant-acceleration
        # one, dt^2/2 a_n, inverted elements after a snap-through had left huge a_n: measured.)
        self.u.x.array[:] = predictor(self.u_n.x.array, self.v_n.x.array, self.a_n.x.array, dt, self.beta)
        self.set_time(t + (1.0 - self.af) * dt)

    def solve(self, t, dt):
        stats = self.solver.solve(fallback=self.u_n.x.array)  # if the predictor left the domain, start from u_n
        # The residual holds at the alpha-level; the end-of-step state must be admissible too (det F > 0), or the
        # next step would start outside the domain.
        if not np.isfinite(assemble_scalar(self._end_energy)):
            raise SolverError("DIVERGED_FUNCTION_DOMAIN (end-of-step state)", stats.newton, float("nan"))
        return stats

    def accept(self, t, dt):
        """Newmark update of v and a at t_{n+1} (dof-wise, exact for Lagrange elements). ``u_alpha_out`` keeps the
        step's alpha-level displacement, where forces balance."""
        u, un, vn, an = self.u.x.array, self.u_n.x.array, self.v_n.x.array, self.a_n.x.array
        a_new = acceleration(u, un, vn, an, dt, self.beta)
        v_new = velocity(vn, an, a_new, dt, self.gamma)
        self.u_alpha_out.x.array[:] = alpha_level(u, un, self.af)
        if self._damp_form is not None:
            self.v_mid.x.array[:] = 0.5 * (vn + v_new)
            self.damping_dissipation += dt * assemble_scalar(self._damp_form)
        un[:] = u
        vn[:] = v_new
        an[:] = a_new
        if self.history is not None:
            self.history(self.u_alpha_out)
