"""Quasi-static stepping: equilibrium of the total energy at each time, the needle position a function of time.

The start of each step is predicted by linear extrapolation of the last two converged states in the load parameter
(the needle travel), not in time: during the velocity ramp equal time steps are unequal travel increments."""

from __future__ import annotations

import dolfinx
import ufl

from .solver import NonlinearSolver
from .stepping import Stepper


class QuasiStatic(Stepper):
    """``energy(w)``: total potential energy form of the displacement expression w; ``set_time(t)`` moves the
    loading (needle) to time t. Optional: ``work(w, v)``, a non-conservative virtual work added to the residual
    (crack tractions), and ``history(u)``, called with each accepted state (irreversible internal variables)."""

    def __init__(self, u: dolfinx.fem.Function, energy, bcs, set_time, solver_options: dict | None = None,
                 load=None, work=None, history=None, **kw):
        V = u.function_space
        self.u, self.set_time, self.history = u, set_time, history
        self.load = load or (lambda t: t)
        v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
        F = ufl.derivative(energy(u), u, v)
        if work is not None and (extra := work(u, v)) is not None:
            F = F + extra
        self.solver = NonlinearSolver(F, ufl.derivative(F, u, du), u, bcs, solver_options, **kw)
        self.u_prev = u.x.array.copy()  # previous converged state (for the predictor)
        self._saved = u.x.array.copy()
        self.step_prev = None  # load increment of the last accepted step

    def save(self):
        self._saved[:] = self.u.x.array

    def restore(self):
        self.u.x.array[:] = self._saved

    def predict(self, t, dt):
        if self.step_prev:
            ratio = (self.load(t + dt) - self.load(t)) / self.step_prev
            self.u.x.array[:] = self._saved + ratio * (self._saved - self.u_prev)
        self.set_time(t + dt)

    def solve(self, t, dt):
        return self.solver.solve(fallback=self._saved)  # if the extrapolation left the domain, start from u_n

    def trial_balanced(self):
        return self.u

    def state(self) -> dict:
        prev = self.u.copy()
        prev.x.array[:] = self.u_prev
        return {"u": self.u.copy(), "u_prev": prev, "step_prev": self.step_prev}

    def load_state(self, state: dict) -> None:
        self.u.x.array[:] = state["u"].x.array
        self.u_prev[:] = state["u_prev"].x.array
        self.step_prev = state["step_prev"]
        self.save()

    def close(self) -> None:
        self.solver.destroy()

    def accept(self, t, dt):
        self.u_prev[:] = self._saved
        self.step_prev = self.load(t) - self.load(t - dt)
        if self.history is not None:
            self.history(self.u)
