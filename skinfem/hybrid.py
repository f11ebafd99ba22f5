"""Quasi-static stepping with dynamic snaps: inertia only where equilibrium is lost.

A slowly driven needle is in equilibrium almost everywhere, but a crack can grow unstably (the puncture is a
snap-through), and a quasi-static step cannot cross that. This stepper takes quasi-static steps; a step quasi-static
cannot take is taken again by implicit dynamics (generalized-alpha) starting from rest at the last equilibrium, and
dynamic steps go on until a quasi-static solve from the current state converges again: the system has reached a
new equilibrium (the crack has arrested). The kinetic energy left at that moment is removed (``relaxed_kinetic``,
mJ of the modelled part, summed) — it is what the real skin would ring away over ~1 ms, during which a needle at
0.36 mm/s moves 0.4 um.

Returning costs a failed quasi-static solve when the snap is still going on, so it is tried after 1, 2, 4, ...
dynamic steps (at most every ``MAX_WAIT`` steps). Abaqus offers the same pairing as a dynamic procedure with
"application = quasi-static"; here the dynamics runs only through the snaps. The alternatives to inertia solve
the snap as a static step, no physical time passing: :class:`Relaxation`, an overdamped implicit pseudo-time flow to
the equilibrium past the snap, and :class:`DynamicRelaxation`, explicit kinetic dynamic relaxation (residuals only).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol

import dolfinx
import numpy as np
import ufl
from mpi4py import MPI

from .assembly import assemble_scalar
from .newmark import GeneralizedAlpha
from .quasistatic import QuasiStatic
from .solver import NonlinearSolver, SolverError, SolveStats
from .stepping import Stepper

#: The longest run of dynamic steps between two attempts to return to quasi-static stepping.
MAX_WAIT = 32
#: Passes of ``settle`` within one step at most (one eroded front layer each); the rest waits for the next step.
MAX_SETTLE = 200
#: A relaxation's confirming solve gets PROBE_ITERATIONS Newton iterations to lower |F| below PROBE_FALL x its start;
#: one that does not is given up (a relaxed state short of the equilibrium: Newton stagnates there), one that does
#: goes on with the rest of the solver's budget, so a try that converges is not cut short.
PROBE_ITERATIONS = 4
PROBE_FALL = 0.5


class Settling(Protocol):
    """What changes the body at a balanced state within a step (the consumed core's front eroding:
    :class:`skinfem.erosion.FrontSettling`)."""

    def settle(self, u: dolfinx.fem.Function, solver: NonlinearSolver) -> bool:
        """Change the body now if the balanced state ``u`` lets it (``solver``: the balancing one); whether it
        changed (the state must then be balanced again)."""
        ...

    def keep(self, u: dolfinx.fem.Function) -> bool:
        """With ``u`` balanced again after a change: whether the change stands (if not, it is undone and the caller
        restores ``u``)."""
        ...


class _Relaxer(ABC):
    """What the two relaxations share: a log, the static Newton solve that confirms an equilibrium, and
    ``solve(static)``: from the current state to an equilibrium that ``static`` confirms."""

    log = None

    @abstractmethod
    def solve(self, static: NonlinearSolver) -> SolveStats: ...

    def close(self) -> None:
        """Free the relaxation's own PETSc objects."""

    def _say(self, msg: str) -> None:
        if self.log is not None:
            self.log("    " + msg)

    def _confirm(self, static: NonlinearSolver, u: dolfinx.fem.Function, newton: int, krylov: int,
                 done: str) -> tuple[SolveStats | None, SolverError | None]:
        """A static Newton solve from the current ``u``: if it converges, the step's stats (``newton``, ``krylov``
        spent before it added) and ``done`` logged; else None, the solve's error (its iterations, how |F| went),
        and ``u`` put back."""
        here = u.x.array.copy()
        try:
            st = static.solve(max_it=PROBE_ITERATIONS)
        except SolverError as probe:
            h = probe.history
            if probe.reason != "DIVERGED_MAX_IT" or len(h) < 2 or not h[-1] < PROBE_FALL * h[0]:
                u.x.array[:] = here
                return None, probe
            try:  # converging: on from the probe's last iterate, as one solve would have gone
                rest = static.solve(max_it=static.max_it - probe.iterations)
            except SolverError as err:
                u.x.array[:] = here
                return None, SolverError(err.reason, probe.iterations + err.iterations, err.residual, err.worst,
                                         h + err.history[1:], probe.krylov + err.krylov)
            st = SolveStats(probe.iterations + rest.newton, probe.krylov + rest.krylov, rest.residual, rest.reason)
        self._say(f"{done}, {newton + st.newton} Newton iterations")
        return SolveStats(newton + st.newton, krylov + st.krylov, st.residual, st.reason), None


class Relaxation(_Relaxer):
    """Pseudo-transient continuation of a quasi-static step Newton cannot take: the overdamped flow
    (1/tau) M (u - u_k) + R(u) = 0 from the last equilibrium, the needle held at the step's position, with the
    pseudo-time step tau (s^2: M is the mass matrix) growing x4 after each easy solve until a Newton solve of the
    static step from u_k converges. The flow goes downhill in energy, so it ends at the stable equilibrium past the
    snap; the crack history is that of a quasi-static step (updated once, on acceptance). ``tau0``: the first
    pseudo-step, small enough that the mass term dominates the stiffest element (rho h^2 / mu)."""

    def __init__(self, u: dolfinx.fem.Function, energy, mass, bcs, tau0: float, work=None,
                 solver_options: dict | None = None, max_steps: int = 200, log=None, **kw):
        V = u.function_space
        self.u, self.tau0, self.max_steps, self.log = u, tau0, max_steps, log
        self.u_k = dolfinx.fem.Function(V)
        self.inv_tau = dolfinx.fem.Constant(V.mesh, 1.0)
        v = ufl.TestFunction(V)
        F = self.inv_tau * mass(u - self.u_k, v) + ufl.derivative(energy(u), u, v)
        if work is not None and (extra := work(u, v)) is not None:
            F = F + extra
        self.solver = NonlinearSolver(F, ufl.derivative(F, u, ufl.TrialFunction(V)), u, bcs, solver_options, **kw)

    def solve(self, static: NonlinearSolver) -> SolveStats:
        """Flow from the current ``u`` to an equilibrium that ``static`` (the quasi-static step's solver) confirms;
        raises :class:`SolverError` if none is reached within ``max_steps`` pseudo-steps or tau below 1e-6 tau0."""
        tau, its, kry, wait, since, taken = self.tau0, 0, 0, 1, 0, 0
        self.u_k.x.array[:] = self.u.x.array
        for _ in range(self.max_steps):
            self.inv_tau.value = 1.0 / tau
            try:
                st = self.solver.solve()
            except SolverError as err:
                its += err.iterations
                self.u.x.array[:] = self.u_k.x.array
                tau *= 0.25
                if tau < 1e-6 * self.tau0:
                    self._say(f"relaxation stalled after {taken} pseudo-steps (tau {tau:.3g} s^2)")
                    raise SolverError(f"relaxation stalled (tau {tau:.3g} s^2)", its, err.residual) from err
                continue
            its, kry, since = its + st.newton, kry + st.krylov, since + 1
            taken += 1
            self.u_k.x.array[:] = self.u.x.array
            if st.newton <= 5:
                tau *= 4.0
            if since >= wait:
                done, failed = self._confirm(static, self.u, its, kry, f"relaxation across a snap: {taken} "
                                             f"pseudo-steps, tau {self.tau0:.3g} -> {tau:.3g} s^2")
                if done is not None:
                    return done
                assert failed is not None
                its += failed.iterations
                wait, since = min(2 * wait, 16), 0
        self._say(f"relaxation reached no equilibrium in {self.max_steps} attempts (tau {tau:.3g} s^2)")
        raise SolverError(f"relaxation reached no equilibrium in {self.max_steps} attempts", its, float("nan"))

    def close(self) -> None:
        self.solver.destroy()


class DynamicRelaxation(_Relaxer):
    """Kinetic dynamic relaxation (Cundall; Barnes) of a quasi-static step Newton cannot take: explicit central
    differences m v' = -R(u), u' = v in a pseudo-time of unit step, from the last equilibrium with the needle held at
    the step's position, the kinetic energy removed (v = 0) at each of its peaks. The masses are fictitious, set
    for stability by Gershgorin's bound on the current tangent, m_i = (safety / 4) sum_j |K_ij| (re-taken every
    ``refresh`` iterations, never lowered; doubled where kinetic peaks come every other iteration, the signature of
    a dof past its limit, e.g. contact just made), so every dof moves at its own stability limit. Only residuals are
    evaluated: nothing is solved on the unstable branch, which is what defeats Newton (and the implicit flows) at
    a snap. A static Newton solve from the current state is tried after ``first_try`` iterations, then at doubling
    intervals (at most every ``max_wait``), and confirms the equilibrium past the snap; the crack history is that
    of a quasi-static step (updated once, on acceptance)."""

    def __init__(self, max_iterations: int = 40000, first_try: int = 200, max_wait: int = 3200,
                 safety: float = 2.0, refresh: int = 500, log=None):
        self.max_iterations, self.first_try, self.max_wait = max_iterations, first_try, max_wait
        self.safety, self.refresh, self.log = safety, refresh, log

    def _masses(self, static: NonlinearSolver, old=None):
        """Gershgorin masses (owned dofs) from the tangent at the current state of ``static.u``."""
        indptr, _, vals = static.assemble_jacobian().getValuesCSR()
        m = 0.25 * self.safety * np.add.reduceat(np.abs(vals), indptr[:-1])
        return m if old is None else np.maximum(m, old)

    def solve(self, static: NonlinearSolver) -> SolveStats:
        """Relax from the current ``static.u`` to an equilibrium that ``static`` confirms; raises
        :class:`SolverError` if none is confirmed within ``max_iterations``."""
        comm = static.u.function_space.mesh.comm
        x, b = static.u.x.petsc_vec, static.b
        start = x.array_r.copy()
        rest = start.copy()  # the last state at rest (a kinetic-energy peak): where an unstable iteration restarts
        m = self._masses(static)
        v = np.zeros_like(m)
        newton = tries = 0
        ke_prev, wait, next_try, peaks, inverted = 0.0, self.first_try, self.first_try, 0, 0
        last_peak, heavier = -10, 0
        for it in range(1, self.max_iterations + 1):
            if static.assemble_residual(x, b):  # an element inverted: the stiffness outgrew the masses
                x.array[:] = rest
                static.u.x.scatter_forward()
                v[:] = 0.0
                m = self._masses(static, 2.0 * m)
                inverted += 1
                continue
            v -= b.array_r / m
            x.array[:] += v
            static.u.x.scatter_forward()
            ke = comm.allreduce(0.5 * float(np.dot(m * v, v)))
            if ke < ke_prev:  # past a peak of kinetic energy: step back to it (about) and stop
                if it - last_peak <= 2:  # peaks every other iteration: some dofs beyond their stability limit (a
                    e = m * v * v        # stiffness the masses miss, e.g. contact just made): make them heavier
                    hot = e >= 0.01 * comm.allreduce(float(e.max(initial=0.0)), op=MPI.MAX)
                    m[hot] *= 2.0
                    heavier += int(hot.sum())
                last_peak = it
                x.array[:] -= v
                static.u.x.scatter_forward()
                v[:] = 0.0
                ke, peaks = 0.0, peaks + 1
                rest[:] = x.array_r
            ke_prev = ke
            if it % self.refresh == 0:
                m = self._masses(static, m)
            if it == next_try:
                r_norm = b.norm()
                tries += 1
                done, failed = self._confirm(static, static.u, newton, 0, f"dynamic relaxation across a snap: "
                                             f"{it} explicit iterations ({peaks} kinetic peaks), {tries} static tries")
                if done is not None:
                    return done
                assert failed is not None
                newton += failed.iterations
                self._say(f"dynamic relaxation: {it} iterations ({peaks} kinetic peaks, {inverted} restarts after "
                          f"an inversion, {heavier} dofs made heavier), |R| {r_norm:.3e} N, static try failed "
                          f"({failed.iterations} Newton, {failed.path()})")
                wait = min(2 * wait, self.max_wait)
                next_try = it + wait
        x.array[:] = start
        static.u.x.scatter_forward()
        self._say(f"dynamic relaxation reached no equilibrium in {self.max_iterations} iterations")
        raise SolverError(f"dynamic relaxation reached no equilibrium in {self.max_iterations} iterations",
                          newton, float("nan"))


class QuasiStaticWithSnaps(Stepper):
    """Drives a :class:`QuasiStatic` and a :class:`GeneralizedAlpha` stepper built on the same displacement ``u``
    (with a :class:`Relaxation`, the step quasi-static cannot take is solved by it instead of by dynamics).
    ``u_report`` holds the displacement where the last accepted step balances (the end of a quasi-static step, the
    alpha-level of a dynamic one); ``kind`` says which kind of step that was, ``snaps`` counts the steps
    quasi-static Newton could not take and ``relaxed_kinetic`` sums the kinetic energy removed on the returns."""

    def __init__(self, static: QuasiStatic, dynamic: GeneralizedAlpha, relaxation: _Relaxer | None = None,
                 settling: Settling | None = None, force=None):
        self.qs, self.ga, self.relax = static, dynamic, relaxation
        self.settling, self.force = settling, force
        self.loaded_force = None  # the needle force (N) at the step's end before settling (the work's end point)
        self.u = static.u
        self.u_report = dolfinx.fem.Function(self.u.function_space, name="displacement_balanced")
        self.kind = "static"  # the last accepted step: static, relaxed (a snap solved by relaxation) or dynamic
        self.snaps = 0
        self.relaxed_kinetic = 0.0
        self._attempt = "static"
        self._wait, self._since = 1, 0
        self._lost_at = None  # start time of the step quasi-static could not take: its retries are dynamic
        self._failed_at = None  # start time of the last failed static step (relaxation: cut back once first)
        self._rest()

    @property
    def dynamic(self) -> bool:
        return self.kind == "dynamic"

    @property
    def af(self) -> float:
        """Where in the last accepted step the balance holds (0: its end)."""
        return self.ga.af if self.dynamic else 0.0

    def _rest(self) -> None:
        """The dynamic stepper's state = the current equilibrium, at rest (M a = -dPi = 0)."""
        self.ga.u_n.x.array[:] = self.u.x.array
        self.ga.v_n.x.array[:] = 0.0
        self.ga.a_n.x.array[:] = 0.0

    def trial_balanced(self):
        return self.ga.trial_balanced() if self._attempt == "dynamic" else self.u

    def state(self) -> dict:
        return {"static": self.qs.state(), "dynamic": self.ga.state(), "u_report": self.u_report.copy(),
                "kind": self.kind, "snaps": self.snaps, "relaxed_kinetic": self.relaxed_kinetic,
                "attempt": self._attempt, "wait": self._wait, "since": self._since, "lost_at": self._lost_at,
                "failed_at": self._failed_at, "loaded_force": self.loaded_force}

    def load_state(self, state: dict) -> None:
        self.ga.load_state(state["dynamic"])
        self.qs.load_state(state["static"])  # the same u: the static stepper's is the one of the last step
        self.u_report.x.array[:] = state["u_report"].x.array
        self.kind, self.snaps, self.relaxed_kinetic = str(state["kind"]), int(state["snaps"]), state["relaxed_kinetic"]
        self._attempt, self._wait, self._since = str(state["attempt"]), int(state["wait"]), int(state["since"])
        self._lost_at, self._failed_at, self.loaded_force = state["lost_at"], state["failed_at"], state["loaded_force"]

    def close(self) -> None:
        self.qs.close()
        self.ga.close()
        if self.relax is not None:
            self.relax.close()

    def save(self):
        self.qs.save()
        self.ga.save()

    def restore(self):
        self.qs.restore()
        self.ga.restore()

    def predict(self, t, dt):
        if self.dynamic:
            self._attempt = "static" if self._since >= self._wait else "dynamic"
        else:
            self._attempt = "dynamic" if self._lost_at == t else "static"
        (self.qs if self._attempt == "static" else self.ga).predict(t, dt)

    def solve(self, t, dt):
        stats = self._solve(t, dt)
        self.loaded_force = None
        if self.settling is not None and self._attempt != "dynamic":
            # the needle does the step's work on the body it started with: the settling after it is at rest
            self.loaded_force = self.force() if self.force is not None else None
            self._settle(stats)
        return stats

    def _settle(self, stats: SolveStats) -> None:
        """Re-balance at the step's load as long as the settling changes the body (cells eroded): a hole that runs
        at a fixed needle position is crossed within the step, each pass solved statically or, failing that, by
        the relaxation from the last balanced state. A pass that the settling does not keep once balanced (a trial
        erosion that did not pay for itself) is undone and ends the settling."""
        settling = self.settling
        assert settling is not None, "settled only with a settling"
        for _ in range(MAX_SETTLE):
            if not settling.settle(self.u, self.qs.solver):
                return
            balanced = self.u.x.array.copy()
            try:
                more = self.qs.solver.solve(fallback=balanced)
            except (SolverError, FloatingPointError):
                if self.relax is None:
                    raise
                self.u.x.array[:] = balanced
                more = self._relax()
            stats.newton += more.newton
            stats.settle_newton += more.newton
            stats.krylov += more.krylov
            if not settling.keep(self.u):
                self.u.x.array[:] = balanced
                return

    def _relax(self) -> SolveStats:
        """A snap solved by the relaxation from the current state: counted, and the step marked relaxed."""
        assert self.relax is not None, "a snap is relaxed only with a relaxation"
        stats = self.relax.solve(self.qs.solver)
        self.snaps += 1
        self._attempt = "relaxed"
        return stats

    def _solve(self, t, dt):
        if self._attempt == "dynamic":
            return self.ga.solve(t, dt)
        try:
            return self.qs.solve(t, dt)
        except (SolverError, FloatingPointError) as err:
            failed = SolverError.iterations_of(err)
            if self.relax is not None and self._failed_at != t:  # cut a step back once before relaxing it: a hard
                self._failed_at = t                               # step, not a snap, is cheaper so
                raise
        self.qs.restore()
        if self.relax is not None:  # the snap as a static step solved by relaxation from the last equilibrium
            stats = self._relax()
            stats.newton += failed
            return stats
        if self.dynamic:  # still snapping: wait longer before the next attempt
            self._wait, self._since = min(2 * self._wait, MAX_WAIT), 0
        else:  # equilibrium lost: this step (and its retries, if it is cut back) is dynamic, from rest
            self._rest()
            self.ga.save()
            self.snaps += 1
            self._wait, self._since, self._lost_at = 1, 0, t
        self._attempt = "dynamic"
        self.ga.predict(t, dt)
        stats = self.ga.solve(t, dt)
        stats.newton += failed
        return stats

    def accept(self, t, dt):
        if self._attempt in ("static", "relaxed"):
            if self.dynamic:
                self.relaxed_kinetic += assemble_scalar(self.ga.kinetic_form)
            self.qs.accept(t, dt)
            self._rest()
            self.u_report.x.array[:] = self.u.x.array
            self.kind = self._attempt
        else:
            self.ga.accept(t, dt)
            self.qs.step_prev = None  # the next quasi-static attempt starts from the state, not an extrapolation
            self.u_report.x.array[:] = self.ga.u_alpha_out.x.array
            self.kind = "dynamic"
            self._since += 1
