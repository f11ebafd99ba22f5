"""Newton's line search "full-or-secant": the full step where it reduces the residual enough, else the secant search.

PETSc's secant search (``l2``) evaluates the residual three times per Newton iteration (at half, and all, of the
step, then at the step it fits), however good the full step is. In a strongly stiffening skin the full step can
overshoot into stretches where the energy explodes, and backtracking (``bt``) then creeps; the secant search finds the
step. This search keeps the full step x - y whenever it passes Armijo's test on the residual norm,

    |F(x - y)|^2 <= (1 - 2 c) |F(x)|^2,   c = 1e-4,

at the cost of that one evaluation, which is handed to SNES as the new iterate's residual (not evaluated again).
Otherwise it fits |F(x - lam y)|^2 through lam = 0, 1/2, 1 and takes the fitted step, as PETSc's ``l2`` with one
iteration does; a full step outside the residual's domain (an element turned inside out) is halved instead.

It runs as the pre-check of PETSc's ``basic`` line search, which then takes the step the pre-check left in y.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

ARMIJO = 1e-4  # Armijo's fraction c of the decrease the residual's linear model promises
STEP_TOLERANCE = 1e-12  # a fitted step shorter than this is replaced by half the step, as in PETSc's l2
MAX_STEP = 1e8  # a fitted step longer than this is not taken (the full step is), as in PETSc's l2


class FullOrSecant:
    """The pre-check that chooses the step; ``evaluate(x, b)`` assembles b = F(x) and returns True (on every rank)
    where F is not finite. ``kept(x, b)`` then hands over the accepted trial's residual."""

    def __init__(self, evaluate: Callable[[PETSc.Vec, PETSc.Vec], bool], x: PETSc.Vec, b: PETSc.Vec, comm):
        self._evaluate = evaluate
        self._w, self._bw = x.duplicate(), b.duplicate()
        self._comm = comm
        self._trial = False  # _w, _bw hold an accepted full step and its residual
        self.full_steps = 0  # Newton iterations that took the full step: one residual
        self.fitted_steps = 0  # that took the secant's fitted step: three (the full step, its half, the fitted)
        self.halved_steps = 0  # whose full step left the residual's domain: two (the full step, its half)

    def _norm2(self, x: PETSc.Vec, y: PETSc.Vec, lam: float) -> float:
        """|F(x - lam y)|^2 (N^2), infinite outside the residual's domain."""
        x.copy(self._w)
        self._w.axpy(-lam, y)
        try:
            bad = self._evaluate(self._w, self._bw)
        except ArithmeticError:
            bad = True
        return np.inf if bad else self._bw.norm() ** 2

    def precheck(self, x: PETSc.Vec, y: PETSc.Vec, f: PETSc.Vec) -> bool:
        """Scale the Newton update y (the step is x - y) to the chosen step; True if y was changed. ``f`` = F(x)."""
        self._trial = False
        f0 = f.norm() ** 2
        f1 = self._norm2(x, y, 1.0)
        if f1 <= (1.0 - 2.0 * ARMIJO) * f0:
            self._trial = True
            self.full_steps += 1
            return False
        if not np.isfinite(f1):
            self.halved_steps += 1
            y.scale(0.5)
            return True
        self.fitted_steps += 1
        fm = self._norm2(x, y, 0.5)
        d1, d0 = 3.0 * f1 - 4.0 * fm + f0, -3.0 * f0 + 4.0 * fm - f1  # the fit's slopes at lam = 1 and 0
        d2 = d1 - d0
        if d2 == 0.0 or not np.isfinite(d2):  # no fit: the full step, as l2 takes it
            return False
        lam = 1.0 - d1 / d2 if d2 > 0.0 else 1.0 + d1 / d2  # downhill in either case
        if lam < STEP_TOLERANCE:
            lam = 0.5
        if not np.isfinite(lam) or lam > MAX_STEP or lam == 1.0:  # no fit: the full step, as l2 takes it
            return False
        y.scale(lam)
        return True

    def kept(self, x: PETSc.Vec, b: PETSc.Vec) -> bool:
        """If x is the accepted full step (on every rank), copy its residual into b and return True."""
        if not self._trial:  # the same on every rank: it follows from global norms
            return False
        self._trial = False
        if not self._comm.allreduce(bool(np.array_equal(self._w.array_r, x.array_r)), op=MPI.LAND):
            return False
        self._bw.copy(b)
        return True

    def forget(self) -> None:
        """No trial is pending (a new solve, or a fault)."""
        self._trial = False

    def destroy(self) -> None:
        self._w.destroy()
        self._bw.destroy()
