"""Contact of the skin surface against the analytic needle: penalty, or augmented Lagrangian.

g is the signed distance (mm) of the current surface point from the needle, k the penalty (N/mm^3). The contact
pressure (MPa, per reference area) is

    p = <lambda - k g>_+,

with lambda = 0 for the pure penalty (p = k <-g>: the penetration grows with the pressure) and, for the augmented
Lagrangian, lambda the pressure at each surface node of the last accepted state, updated once per accepted step by
Uzawa's rule lambda <- <lambda - k g>_+ (:class:`ContactMultiplier`). At a fixed lambda the pressure derives from the
energy per reference area (<lambda - k g>_+^2 - lambda^2) / (2 k) (mJ/mm^2; the pure penalty's 1/2 k <-g>^2); the
penetration an augmented step leaves is that of the step's pressure increment, so that over steps the contact
tends to the impenetrable limit whatever k. The force on the needle is the integral of -p grad(g) (N).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import dolfinx
import numpy as np
import ufl
from mpi4py import MPI

from .needle import needle_coordinates, signed_distance


@dataclass
class PenaltyContact:
    shape: Any  # a skinfem.needle.SymbolicNeedle: the needle's numbers as Constants
    kind: str  # 'axisymmetric', 'plane-strain' or '3d'
    penalty: Any  # dolfinx Constant: k (N/mm^3); Constants, not numbers, so a scene's values share compiled forms
    tip_height: Any  # dolfinx Constant: current height of the needle tip (mm)
    multiplier: Any = None  # augmented Lagrangian: lambda (MPa), a nodal scalar Function; None: pure penalty

    def gap(self, x):
        return signed_distance(self.shape, x, self.tip_height, self.kind)

    def penetration(self, x):
        g = self.gap(x)
        return ufl.conditional(ufl.lt(g, 0.0), -g, 0.0)

    def _trial_pressure(self, g):
        """lambda - k g (MPa): the pressure where positive."""
        return -self.penalty * g if self.multiplier is None else self.multiplier - self.penalty * g

    def energy_density(self, x):
        """Contact energy per reference area (mJ/mm^2) at current positions x (see the module's docstring)."""
        if self.multiplier is None:
            pen = self.penetration(x)
            return 0.5 * self.penalty * pen * pen
        p = self.pressure(x)
        return (p * p - self.multiplier * self.multiplier) / (2.0 * self.penalty)

    def pressure(self, x):
        """Contact pressure (MPa, per reference area) at current positions x."""
        q = self._trial_pressure(self.gap(x))
        return ufl.conditional(ufl.gt(q, 0.0), q, 0.0)

    def backing_force_density(self, x, axis: int):
        """Axial force on the patch's backing per reference area (+ = pushing it back up; 0 without a backing):
        where the backing is the part of the needle's surface nearest to x and x is past it."""
        rho, zeta, _ = needle_coordinates(x, self.tip_height, self.kind)
        gp = self.shape.backing_gap(rho, zeta)
        if gp is None:
            return ufl.as_ufl(0.0)
        return ufl.conditional(ufl.le(gp, self.gap(x)), self.needle_force_density(x, axis), 0.0)

    def needle_force_density(self, x, axis: int):
        """Axial force on the needle per reference area (+ = pushing the needle back up)."""
        xv = ufl.variable(x)
        n = ufl.diff(self.gap(xv), xv)
        return -self.pressure(xv) * n[axis]


#: Uzawa passes within one step at most (the step is solved again after each).
PASSES = 10


class ContactMultiplier:
    """The augmented Lagrangian's lambda (MPa): a scalar Lagrange Function with the displacement's nodes, updated at
    the nodes from their signed distances after each accepted step, and within a step (a
    :class:`skinfem.stepping.Constraint`) while a node is more than ``tolerance`` (mm) inside the needle.
    ``gaps(w)``: (the signed distances (mm) of every local node displaced by w, whether the contact acts on each or
    None: all); ``penetration(w)``: the deepest penetration (mm) over all ranks."""

    def __init__(self, V: dolfinx.fem.FunctionSpace, penalty: float, tolerance: float, gaps, penetration):
        degree = V.ufl_element().basix_element.degree
        self.field = dolfinx.fem.Function(dolfinx.fem.functionspace(V.mesh, ("Lagrange", degree)),
                                          name="contact_multiplier")
        if not np.array_equal(self.field.function_space.dofmap.list, V.dofmap.list):
            raise RuntimeError("the contact multiplier's nodes are not the displacement's")  # nodal gaps index both
        self.penalty, self.tolerance = penalty, tolerance
        self.gaps, self.penetration = gaps, penetration
        self.passes = 0  # Uzawa passes within the current step
        self._saved: tuple[np.ndarray, np.ndarray | None] = (self.field.x.array.copy(), None)
        self._next: np.ndarray | None = None  # the update of the last accepted state, in force from the next step

    def _uzawa(self, gaps: np.ndarray, surface: np.ndarray | None) -> np.ndarray:
        """lambda <- <lambda - k g>_+ at every local node (ghosts included) from its gap (``gaps(w)``); 0 at the nodes
        the contact cannot act on (those only eroded cells hold, and those inside a living body: a multiplier gathered
        there, where no pressure pushes the node out, would act at once when a cell beside it goes)."""
        lam = np.maximum(self.field.x.array - self.penalty * gaps, 0.0)
        if surface is not None:
            lam[~surface] = 0.0
        return lam

    def update(self, w) -> None:
        """Uzawa's step at the accepted state w; the new lambda acts from the next step (:meth:`start_step`): the
        accepted state's pressure and force stay those it was solved with."""
        self._next = self._uzawa(*self.gaps(w))

    def save(self) -> None:
        self._saved = (self.field.x.array.copy(), None if self._next is None else self._next.copy())
        self.passes = 0

    def restore(self) -> None:
        self.field.x.array[:] = self._saved[0]
        self._next = None if self._saved[1] is None else self._saved[1].copy()
        self.passes = 0

    def augment(self, w) -> bool:
        """Within a step: an Uzawa pass in force at once when the trial state w leaves a node the contact acts on
        more than the tolerance inside the needle (at most PASSES a step); whether one was made."""
        if self.passes >= PASSES:
            return False
        gaps, surface = self.gaps(w)
        if self._deepest_acted_on(w, gaps, surface) <= self.tolerance:
            return False
        self.field.x.array[:] = self._uzawa(gaps, surface)
        self.passes += 1
        return True

    def _deepest_acted_on(self, w, gaps: np.ndarray, surface: np.ndarray | None) -> float:
        """The largest penetration (mm) over all ranks of the nodes a pass can move: with a consumed core, those the
        contact acts on. A node of a living cell inside the needle but away from the hole (a folded cell lets one
        in) holds no multiplier, so no pass changes it: counting it would spend a step's every pass for nothing."""
        if surface is None:
            return self.penetration(w)
        g = gaps[surface]
        local = float(-g.min()) if g.size else 0.0
        return max(0.0, self.field.function_space.mesh.comm.allreduce(local, op=MPI.MAX))

    def start_step(self) -> None:
        """Put the last update in force (called before the needle moves)."""
        if self._next is not None:
            self.field.x.array[:] = self._next
            self._next = None

    def state(self) -> dict:
        """lambda for the next step."""
        lam = self.field.copy()
        if self._next is not None:
            lam.x.array[:] = self._next
        return {"lambda": lam}

    def load_state(self, state: dict) -> None:
        self.field.x.array[:] = state["lambda"].x.array
        self._next = None
