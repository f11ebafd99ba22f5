"""A rigid needle (or patch) moving under the skin's contact force: impact applicators.

The needle travel s (mm, + into the skin) obeys m s'' = F_d - F_c(u, s): mass m (t), constant drive force F_d
(N), contact force F_c of the skin on the needle (N, + resisting). It is integrated with the skin's own
generalized-alpha scheme (same Newmark updates, the balance at the same alpha-levels: F_c is evaluated with the skin
at u_{n+1-af} and the needle at s_{n+1-af}), so the coupled system keeps the scheme's accuracy and its energy and
momentum balances. The coupling is a converged iteration: for a trial s_{n+1} the skin step is solved with the
needle held there, and s_{n+1} is corrected by secant steps on the needle's residual
R(s) = m s''_{n+1-am} + F_c - F_d until |R| <= rtol (|F_c| + |F_d| + |m s''|) + atol, or until the correction is
below the resolution of s in floating point (at dt ~ 1e-9 s the inertia term alone is ~1e9 N/mm). The needle's
inertia term dominates dR/ds at small steps (m (1 - am) / (beta dt^2)), so it converges in a few iterations.
"""

from __future__ import annotations

import numpy as np

from . import newmark
from .solver import SolverError, SolveStats
from .stepping import Stepper


class NeedleImpact(Stepper):
    """``skin``: a :class:`skinfem.newmark.GeneralizedAlpha` built with a ``set_time`` that does not move the needle;
    ``place(s)`` puts the needle at travel s (mm); ``contact_force()`` assembles F_c (N) for the skin's alpha-level
    displacement and the needle where it was placed. ``mass`` (t), ``v0`` (mm/s), ``drive`` (N)."""

    def __init__(self, skin, place, contact_force, mass: float, v0: float, drive: float = 0.0,
                 s0: float = 0.0, rtol: float = 1e-8, atol: float = 1e-12, max_iterations: int = 30):
        self.skin, self.place, self.contact_force = skin, place, contact_force
        self.m, self.drive = mass, drive
        self.am, self.af, self.beta, self.gamma = skin.am, skin.af, skin.beta, skin.gamma
        self.s, self.v, self.a = s0, v0, drive / mass  # the needle starts clear of the skin
        self.rtol, self.atol, self.max_iterations = rtol, atol, max_iterations
        self.k_contact = 0.0  # dF_c/ds of the last step (secant), the first guess of the next
        self._s_trial = s0

    # the needle's Newmark relations at trial end-of-step travel s
    def _acc(self, s: float, dt: float) -> float:
        return newmark.acceleration(s, self.s, self.v, self.a, dt, self.beta)

    def _residual(self, s: float, dt: float, force: float) -> float:
        a_alpha = newmark.alpha_level(self._acc(s, dt), self.a, self.am)
        return self.m * a_alpha + force - self.drive

    def trial_balanced(self):
        return self.skin.trial_balanced()

    def state(self) -> dict:
        return {"skin": self.skin.state(), "s": self.s, "v": self.v, "a": self.a, "s_trial": self._s_trial,
                "k_contact": self.k_contact}

    def load_state(self, state: dict) -> None:
        self.skin.load_state(state["skin"])
        self.s, self.v, self.a = float(state["s"]), float(state["v"]), float(state["a"])
        self._s_trial, self.k_contact = float(state["s_trial"]), float(state["k_contact"])

    def close(self) -> None:
        self.skin.close()

    def save(self):
        self.skin.save()

    def restore(self):
        self.skin.restore()

    def predict(self, t, dt):
        self.skin.predict(t, dt)
        self._s_trial = newmark.predictor(self.s, self.v, self.a, dt, self.beta)

    def _solve_at(self, s: float, t: float, dt: float) -> tuple[float, float, SolveStats]:
        """Solve the skin step with the needle at the alpha-level of trial end travel s: (residual, F_c, stats)."""
        self.place(newmark.alpha_level(s, self.s, self.af))
        stats = self.skin.solve(t, dt)
        force = self.contact_force()
        return self._residual(s, dt, force), force, stats

    def solve(self, t, dt):
        k_inertia = self.m * (1.0 - self.am) / (self.beta * dt * dt)
        slope = k_inertia + (1.0 - self.af) * self.k_contact
        s, s_prev, R_prev = self._s_trial, None, None
        newton = krylov = 0
        for _ in range(self.max_iterations + 1):
            R, force, stats = self._solve_at(s, t, dt)
            newton, krylov = newton + stats.newton, krylov + stats.krylov
            secant = (R - R_prev) / (s - s_prev) if s_prev is not None and s != s_prev else None
            scale = abs(force) + abs(self.drive) + abs(self.m * self._acc(s, dt))
            converged = abs(R) <= self.rtol * scale + self.atol
            if converged and secant is not None:
                self.k_contact = max(0.0, (secant - k_inertia) / (1.0 - self.af))
            if not converged and secant is not None and secant > 0.1 * k_inertia:
                slope = secant
            ds = R / slope
            if converged or abs(ds) <= 8.0 * np.finfo(float).eps * max(abs(s), abs(self.s), 1e-6):
                self._s_trial = s
                return SolveStats(newton, krylov, stats.residual, stats.reason)
            s_prev, R_prev, s = s, R, s - ds
        raise SolverError(f"needle-skin coupling not converged in {self.max_iterations} iterations "
                          f"(needle residual {R:.3e} N)", newton, abs(R))

    def accept(self, t, dt):
        s = self._s_trial
        a_new = self._acc(s, dt)
        self.v = newmark.velocity(self.v, self.a, a_new, dt, self.gamma)
        self.s, self.a = s, a_new
        self.skin.accept(t, dt)

    def energy(self) -> float:
        """Kinetic energy of the needle (mJ)."""
        return 0.5 * self.m * self.v * self.v
