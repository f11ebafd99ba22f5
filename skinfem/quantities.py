"""What a converged step reports: the history's columns, as objects (units in the column names: mm, N, MPa, mJ, s).

A :class:`Quantity` names its columns and measures them at an accepted step (:class:`Step`) from the state the
step converged to. The :class:`Registry` is the run's ordered list of them: its columns are the history's, and a
row is every quantity's measure in turn, so a later quantity may read an earlier one's columns from the row (the
energy audit reads the needle force). A quantity that accumulates over the run (the external work, the iteration
totals) owns that sum and gives it to the checkpoint by ``state()``/``load_state()``. The energy audit's words, the
events, the summary and the plots read the rows.

The whole needle's forces and energies are reported: the model holds 1/replicas of the skin (a plane-strain slab's
half, a quarter), so its integrals are multiplied by ``replicas``.
"""

from __future__ import annotations

import dataclasses
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import basix
import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from mpi4py import MPI

from .assembly import assemble_scalar, assemble_vector, compile_form
from .problem import Problem
from .stepping import StepInfo


@dataclass(frozen=True)
class Step:
    """An accepted step: the stepper's report, the time at which forces balance (the alpha-level of a dynamic
    step, s) and the needle travel of the accepted solve (mm)."""

    info: StepInfo
    t_eval: float
    travel: float


class Quantity(ABC):
    """Some columns of the history, measured at every accepted step."""

    @abstractmethod
    def columns(self) -> list[str]:
        """The column names, in order (each with its unit)."""

    @abstractmethod
    def measure(self, step: Step, row: dict) -> dict:
        """The columns' values at ``step``; ``row`` holds the columns measured before this quantity's."""

    def state(self) -> dict:
        """What this quantity accumulates over the run (empty: nothing)."""
        return {}

    def load_state(self, state: dict) -> None:
        """Continue from :meth:`state` of an earlier run."""


Q = TypeVar("Q", bound=Quantity)


class Registry:
    """The run's quantities in column order."""

    def __init__(self, quantities: Sequence[Quantity]):
        self.quantities = list(quantities)
        self.columns = [c for q in self.quantities for c in q.columns()]

    def measure(self, step: Step) -> dict:
        row: dict = {}
        for q in self.quantities:
            row.update(q.measure(step, row))
        return row

    def state(self) -> dict:
        return {type(q).__name__: q.state() for q in self.quantities if q.state()}

    def load_state(self, state: dict) -> None:
        for q in self.quantities:
            if type(q).__name__ in state:
                q.load_state(state[type(q).__name__])

    def __getitem__(self, kind: type[Q]) -> Q:
        """The registry's quantity of class ``kind``."""
        return next(q for q in self.quantities if isinstance(q, kind))


class Clock(Quantity):
    """Time of the step's end (s) and the time at which its forces balance (s)."""

    def columns(self) -> list[str]:
        return ["time_s", "balance_time_s"]

    def measure(self, step: Step, row: dict) -> dict:
        return dict(time_s=step.info.time, balance_time_s=step.t_eval)


class NeedleTravel(Quantity):
    """How far the needle has moved (mm) and its tip's travel past first touch (``needle_depth_mm``, mm: travel
    minus the initial gap; below the undeformed surface)."""

    def __init__(self, initial_gap: float):
        self.gap = initial_gap

    def columns(self) -> list[str]:
        return ["needle_travel_mm", "needle_depth_mm"]

    def measure(self, step: Step, row: dict) -> dict:
        return dict(needle_travel_mm=step.travel, needle_depth_mm=step.travel - self.gap)


class NeedleForces(Quantity):
    """The needle's axial force on the skin (N; friction and the backing included), the fixed supports' axial
    reaction (N; it balances the needle force at equilibrium), the friction and backing parts (N), the contact area
    (mm^2) and the deepest penetration of a skin node into the needle (mm; ``deepest_at``: that node's reference
    position, mm)."""

    def __init__(self, problem: Problem, w):
        self.p, self.w, self.k = problem, w, problem.model.replicas
        self.force = compile_form(problem.force_form(w))
        self.area = compile_form(problem.contact_area_form(w))
        backed = problem.scene.needle.backing_radius_mm is not None
        self.backing = compile_form(problem.backing_force_form(w)) if backed else None
        v = ufl.TestFunction(problem.V)
        f_int = ufl.derivative(problem.elastic_energy(problem.u), problem.u, v)
        if problem.cracks:
            f_int = f_int + problem.cohesive_work(problem.u, v)
        self.f_int = compile_form(f_int)
        self.f_vec = dolfinx.fem.petsc.create_vector(self.f_int)
        Vz = problem.V.sub(problem.axis)
        fdim = problem.model.mesh.topology.dim - 1
        dofs = dolfinx.fem.locate_dofs_topological(Vz, fdim, problem.fixed_facets)
        nown = problem.V.dofmap.index_map.size_local * problem.V.dofmap.index_map_bs
        # a dof owned here may lie on fixed facets only another rank holds: mark on every rank, gather at the owner
        marker = dolfinx.fem.Function(problem.V)
        marker.x.array[dofs] = 1.0
        marker.x.scatter_reverse(dolfinx.la.InsertMode.add)
        self.fixed_z = np.flatnonzero(marker.x.array[:nown] > 0.0).astype(np.int32)
        self.deepest_at: np.ndarray | None = None

    def columns(self) -> list[str]:
        return ["reaction_force_N", "support_reaction_N", "friction_force_N", "backing_force_N", "contact_area_mm2",
                "max_penetration_mm"]

    def support_reaction(self) -> float:
        """Axial force of the fixed supports on the skin (N, the modelled part)."""
        assemble_vector(self.f_vec, self.f_int)
        local = float(self.f_vec.array_r[self.fixed_z].sum())
        return self.p.model.mesh.comm.allreduce(local, op=MPI.SUM)

    def measure(self, step: Step, row: dict) -> dict:
        p, w, k = self.p, self.w, self.k
        penetration, self.deepest_at = p.nodes.deepest(w)
        return dict(reaction_force_N=k * assemble_scalar(self.force),
                    support_reaction_N=k * self.support_reaction(),
                    friction_force_N=k * p.friction.force(w) if p.friction is not None else 0.0,
                    backing_force_N=k * assemble_scalar(self.backing) if self.backing is not None else 0.0,
                    contact_area_mm2=k * assemble_scalar(self.area),
                    max_penetration_mm=penetration)


class TipPosition(Quantity):
    """Where the tip is in the skin: its depth below the deformed surface next to the needle (mm), the surface
    dimple there (mm, the surface's sink; positive down) and the layer of the material under the tip, read in the
    deformed configuration ("above" before the tip is in the skin)."""

    def __init__(self, problem: Problem, w):
        self.p, self.w = problem, w
        self.gap = problem.scene.needle.initial_gap_mm
        self.names, self.bottoms = problem.model.layer_names, problem.scene.skin.layer_bottoms_mm

    def columns(self) -> list[str]:
        return ["tip_below_deformed_surface_mm", "surface_dimple_mm", "tip_layer"]

    def measure(self, step: Step, row: dict) -> dict:
        rim, material = self.p.nodes.surface_and_tip(self.w)
        below = rim - (self.gap - step.travel)
        layer = ("above" if below <= 0 or not np.isfinite(material)
                 else self.names[min(int(np.searchsorted(self.bottoms, material)), len(self.names) - 1)])
        return dict(tip_below_deformed_surface_mm=below, surface_dimple_mm=-rim, tip_layer=layer)


class Stresses(Quantity):
    """The largest von Mises stress of each layer's living cells (MPa, at the stress points) and the smallest
    det F (-). Keeps the cells' mean von Mises stress of the last step (``cells``) for the fields and pictures."""

    def __init__(self, problem: Problem, w):
        self.p = problem
        msh = problem.model.mesh
        pts, _ = basix.make_quadrature(msh.basix_cell(), problem.stress_points_degree)
        vms, J = problem.stress_expression(w)
        self.vm_exprs = [dolfinx.fem.Expression(vm, pts) for vm in vms]
        self.J_expr = dolfinx.fem.Expression(J, pts)
        self.ncell = msh.topology.index_map(msh.topology.dim).size_local
        self.layer_cells = [c[c < self.ncell].astype(np.int32) for c in
                            (problem.model.layer_cells(i) for i in range(len(problem.layers)))]
        self.names = problem.model.layer_names
        self.cells: np.ndarray | None = None

    def columns(self) -> list[str]:
        return [f"max_von_mises_MPa_{n}" for n in self.names] + ["min_det_F"]

    def measure(self, step: Step, row: dict) -> dict:
        comm, msh = self.p.model.mesh.comm, self.p.model.mesh
        vm_cells = np.zeros(self.ncell)
        vmax, jmin = [], np.inf
        living = self.layer_cells
        if self.p.erosion is not None:  # the consumed core's eroded cells are no longer skin
            alive = self.p.erosion.cell_alive()
            living = [c[alive[c]] for c in living]
        for expr, cells in zip(self.vm_exprs, living):
            vals = expr.eval(msh, cells).reshape(cells.size, -1) if cells.size else np.zeros((0, 1))
            vm_cells[cells] = vals.mean(axis=1) if cells.size else 0.0
            vmax.append(comm.allreduce(float(vals.max()) if vals.size else 0.0, op=MPI.MAX))
            if cells.size:
                jmin = min(jmin, float(self.J_expr.eval(msh, cells).min()))
        self.cells = vm_cells
        return {**{f"max_von_mises_MPa_{n}": v for n, v in zip(self.names, vmax)},
                "min_det_F": comm.allreduce(jmin, op=MPI.MIN)}


class Distortion(Quantity):
    """Living cells the displacement has folded (``folded_cells``, -): the deformed map of a cell turned inside out
    somewhere, det(I + grad u) <= 0 at one of its vertices, edge midpoints or centre, though it may stay positive at
    the quadrature points the energy is integrated at. Such a cell holds no material configuration: the mesh cannot
    follow the skin there (a carried layer squeezed round the tip). In r-z the in-plane map is checked (the hoop
    stretch stays positive off the axis). Keeps the worst cell of the last step (``worst``) for the messages."""

    def __init__(self, problem: Problem, w):
        self.p = problem
        msh = problem.model.mesh
        cell = msh.basix_cell()
        vertices = basix.geometry(cell)
        edges = [vertices[e].mean(axis=0) for e in basix.topology(cell)[1]]
        pts = np.vstack([vertices, edges, vertices.mean(axis=0, keepdims=True)])
        grad = ufl.grad(w)
        self.J_expr = dolfinx.fem.Expression(ufl.det(ufl.Identity(msh.geometry.dim) + grad), pts)
        self.ncell = msh.topology.index_map(msh.topology.dim).size_local
        self.cells = np.arange(self.ncell, dtype=np.int32)
        self.w = w
        self.worst: dict | None = None  # the most folded cell of the last step (all ranks), or None

    def columns(self) -> list[str]:
        return ["folded_cells"]

    def measure(self, step: Step, row: dict) -> dict:
        msh = self.p.model.mesh
        cells = self.cells
        if self.p.erosion is not None:  # eroded cells are no longer skin
            cells = cells[self.p.erosion.cell_alive()[cells]]
        J = self.J_expr.eval(msh, cells).reshape(cells.size, -1).min(axis=1) if cells.size else np.zeros(0)
        folded = J <= 0.0
        comm = msh.comm
        count = comm.allreduce(int(folded.sum()), op=MPI.SUM)
        self.worst = None
        if folded.any():
            k = int(np.argmin(J))
            c = cells[k:k + 1]
            X = dolfinx.mesh.compute_midpoints(msh, msh.topology.dim, c)[0]
            gdim = msh.geometry.dim
            x = X[:gdim] + self.w.eval(X.reshape(1, 3), c).ravel()[:gdim]
            mine = (float(J[k]), X[:gdim].tolist(), x.tolist(), int(self.p.layer_of_cell[c[0]]))
        else:
            mine = (np.inf, [], [], -1)
        if count:  # every rank knows the count: the gather only when some cell is folded
            best = min(comm.allgather(mine), key=lambda m: m[0])
            self.worst = dict(det_F=best[0], X_mm=best[1], x_mm=best[2], layer=self.p.layers[best[3]].name)
        return {"folded_cells": count}


class CrackExtent(Quantity):
    """How far the skin is cut (mm below the undeformed surface): cracked from the surface down to, the deepest
    failed and the deepest damaged point, over every crack plane or the consumed core (0 without fracture); the
    farthest damaged point from the axis (mm); the crack area (mm^2, the traction-free surface of the whole body,
    a consumed core's hole walls and floor); the crack's lead (mm): how far below the needle's apex the front of
    its cohesive zone on the path is (< 0: the apex presses on uncut skin; nan without a symmetry-plane crack); the
    consumed core's front loading (-): the largest strain energy density of its front cells over their W_c, averaged
    with the nonlocal criterion (below 1 the needle carries the core: nothing goes at the next step; nan without a
    core)."""

    def __init__(self, problem: Problem, w):
        self.p, self.w = problem, w
        self.failed = [compile_form(c.failed_area_form()) for c in problem.cracks]
        self.hole = (compile_form(problem.erosion.exposed(problem.w) * problem.dS_exposed)  # walls and floor
                     if problem.erosion is not None else None)

    def columns(self) -> list[str]:
        return ["crack_area_mm2", "crack_through_mm", "crack_failed_depth_mm", "crack_damaged_depth_mm",
                "crack_damaged_radius_mm", "crack_lead_mm", "core_front_loading"]

    def measure(self, step: Step, row: dict) -> dict:
        p, w = self.p, self.w
        comm = p.model.mesh.comm
        tip_height = p.scene.needle.initial_gap_mm - step.travel
        # the crack surface of the whole body: each modelled face is half of its crack plane's (the plane-strain
        # slab and the half model hold a whole crack face: replicas 2; a quarter holds half of each: replicas 4)
        area = 0.5 * p.model.replicas * sum(assemble_scalar(f) for f in self.failed)
        if self.hole is not None:  # the hole's walls and floor: the whole crack surface (x2 for the strip's mirror)
            area += p.model.replicas * assemble_scalar(self.hole)
        out = dict(crack_area_mm2=area, crack_through_mm=0.0, crack_failed_depth_mm=0.0, crack_damaged_depth_mm=0.0,
                   crack_damaged_radius_mm=0.0, crack_lead_mm=np.nan, core_front_loading=np.nan)
        tol = 0.1 * p.scene.mesh.h_path
        for c in p.cracks:
            pressed = p.nodes.gaps(c.X, c.nodes, w) < tol  # the path's nodes on the needle (or in it)
            d = c.depths(comm, pressed, path_radius=p.scene.needle.tip_radius_mm)
            out["crack_through_mm"] = max(out["crack_through_mm"], d[0])
            out["crack_failed_depth_mm"] = max(out["crack_failed_depth_mm"], d[1])
            out["crack_damaged_depth_mm"] = max(out["crack_damaged_depth_mm"], d[2])
            out["crack_damaged_radius_mm"] = max(out["crack_damaged_radius_mm"], c.reach(comm))
            lead = tip_height - c.front_height(comm, w, path_radius=p.scene.needle.tip_radius_mm)
            if np.isfinite(lead):  # not if this plane's path has no intact node left
                out["crack_lead_mm"] = float(np.fmax(out["crack_lead_mm"], lead))
        if p.erosion is not None:  # an eroded cell is a failed one: no softening zone to report apart
            through, deepest, radius = p.erosion.depths()
            out.update(crack_through_mm=through, crack_failed_depth_mm=deepest, crack_damaged_depth_mm=deepest,
                       crack_damaged_radius_mm=radius, core_front_loading=p.erosion.front_ratio())
        return out


#: The audit's stored and dissipated terms (mJ), in column order, besides the work and the residual.
ENERGY_TERMS = ("elastic_energy_mJ", "contact_energy_mJ", "cohesive_stored_mJ", "cohesive_dissipation_mJ",
                "eroded_energy_mJ", "friction_dissipation_mJ",
                "kinetic_energy_mJ", "damping_dissipation_mJ", "relaxed_kinetic_mJ")


class ContactAccount:
    """The augmented Lagrangian's contact in the energy audit (mJ, the modelled part): the work done into the contact
    over the run, step by step. Psi_lambda of :mod:`skinfem.contact` is the contact's potential at a fixed lambda;
    along a path on which lambda changes too, the work into the contact is the change of Psi (each state at its own
    lambda) less the integral of dPsi/dlambda = (p - lambda)/k over lambda's change. A step solved at one lambda
    (no Uzawa pass within it: lambda changed once, at its start, at a fixed state) puts Psi_lambda(end) -
    Psi_lambda(start) into it, both at that lambda, the update's integral being exact there. A step whose passes
    changed lambda within it is counted along the path its accepted ends span: Psi at each end at the lambda it was
    solved with, less the lambda-integral by the trapezoid rule between the two ends. (Psi at the last step alone
    forgets every earlier step's work; the chain of a step's solves counts the passes' relaxation; the trapezoid of
    the nodal forces misjudges the contact's nodes sliding round the tip or jumping at a snap.) Holds the last
    accepted state, the needle's position then and the lambda it was solved with (its state)."""

    def __init__(self, problem: Problem, w):
        if problem.multiplier is None:
            raise ValueError("the contact account is the augmented Lagrangian's: this problem has no multiplier")
        self.p, self.w, self.multiplier = problem, w, problem.multiplier
        lam = self.multiplier.field
        self.start = dolfinx.fem.Function(w.function_space, name="contact_account_start")  # the last accepted (mm)
        self.start.x.array[:] = w.x.array
        self.lam_start = dolfinx.fem.Function(lam.function_space, name="contact_account_lambda")  # its lambda (MPa)
        self.lam_start.x.array[:] = lam.x.array
        self.tip = dolfinx.fem.Constant(problem.model.mesh, float(problem.tip.value))
        contact = problem.contact  # the step's lambda and needle
        then = dataclasses.replace(contact, tip_height=self.tip)  # the needle where the step began
        solved = dataclasses.replace(then, multiplier=self.lam_start)  # and the lambda the start was solved with
        x_a, x_b = problem.kin.position(self.start), problem.kin.position(w)
        self.psi_now_start = compile_form(problem.on_surface(then.energy_density(x_a)))
        self.psi_solved_start = compile_form(problem.on_surface(solved.energy_density(x_a)))
        self.psi_end = compile_form(problem.contact_energy(w))
        k = contact.penalty
        slope = 0.5 * ((solved.pressure(x_a) - self.lam_start) + (contact.pressure(x_b) - lam)) / k
        self.lam_integral = compile_form(problem.on_surface(slope * (lam - self.lam_start)))
        self.energy = 0.0

    def advance(self) -> None:
        """At an accepted step: add its work into the contact; its state becomes the next step's start."""
        if self.multiplier.passes == 0:
            work = assemble_scalar(self.psi_end) - assemble_scalar(self.psi_now_start)
        else:
            work = (assemble_scalar(self.psi_end) - assemble_scalar(self.psi_solved_start)
                    - assemble_scalar(self.lam_integral))
        self.energy += work
        self.start.x.array[:] = self.w.x.array
        self.lam_start.x.array[:] = self.multiplier.field.x.array
        self.tip.value = float(self.p.tip.value)

    def state(self) -> dict:
        return {"energy": self.energy, "tip": float(self.tip.value), "start": self.start, "lambda": self.lam_start}

    def load_state(self, state: dict) -> None:
        self.energy = float(state["energy"])
        self.tip.value = state["tip"]
        self.start.x.array[:] = state["start"].x.array
        self.lam_start.x.array[:] = state["lambda"].x.array


class EnergyAudit(Quantity):
    """The energy balance of the whole body (mJ): the needle's work (trapezoids of force x travel, the force a
    hybrid step's snap was loaded with where it has one) = strain + contact + cohesive stored and dissipated +
    eroded + friction dissipated + kinetic + Rayleigh damping dissipated + kinetic energy removed by relaxation
    + residual (the numerical dissipation; >= 0 in a sound run), and an impact needle's own kinetic energy. The
    contact term is the penalty's stored energy, or the augmented Lagrangian's work into the contact
    (:class:`ContactAccount`). Accumulates the work (its state)."""

    def __init__(self, problem: Problem, w, dynamic: bool, skin, hybrid=None, impact=None):
        self.p, self.k = problem, problem.model.replicas
        self.dynamic, self.skin, self.hybrid, self.impact = dynamic, skin, hybrid, impact
        self.elastic = compile_form(problem.elastic_energy(w))
        self.account = ContactAccount(problem, w) if problem.multiplier is not None else None
        self.penalty = compile_form(problem.contact_energy(w)) if self.account is None else None
        self.cohesive = [tuple(compile_form(f) for f in c.energy_forms(w)) for c in problem.cracks]
        self.ext = dict(W=0.0, travel=0.0, force=0.0, W_max=0.0)

    def columns(self) -> list[str]:
        return ["external_work_mJ", *ENERGY_TERMS[:8], "needle_kinetic_energy_mJ", "relaxed_kinetic_mJ",
                "energy_residual_mJ"]

    def stored(self) -> dict[str, float]:
        """Energies of the modelled part (mJ): strain, contact (the augmented Lagrangian's account up to the last
        accepted step), cohesive (stored, dissipated), eroded, friction dissipated."""
        p = self.p
        contact = self.account.energy if self.account is not None else assemble_scalar(self.penalty)
        e = dict(elastic_energy_mJ=assemble_scalar(self.elastic), contact_energy_mJ=contact,
                 cohesive_stored_mJ=0.0, cohesive_dissipation_mJ=0.0)
        for diss, stored in self.cohesive:
            e["cohesive_dissipation_mJ"] += assemble_scalar(diss)
            e["cohesive_stored_mJ"] += assemble_scalar(stored)
        e["eroded_energy_mJ"] = p.erosion.eroded_energy if p.erosion is not None else 0.0
        e["friction_dissipation_mJ"] = p.friction.dissipated if p.friction is not None else 0.0
        return e

    def measure(self, step: Step, row: dict) -> dict:
        k, ext, hybrid = self.k, self.ext, self.hybrid
        if self.account is not None:
            self.account.advance()
        loaded = hybrid.loaded_force if hybrid and hybrid.loaded_force is not None else row["reaction_force_N"]
        ext["W"] += 0.5 * (ext["force"] + loaded) * (step.travel - ext["travel"])
        ext["travel"], ext["force"] = step.travel, row["reaction_force_N"]
        energies = {key: k * val for key, val in self.stored().items()}
        relaxed = k * hybrid.relaxed_kinetic if hybrid else 0.0
        kinetic = k * assemble_scalar(self.skin.kinetic_form) if self.dynamic else 0.0
        damping = k * self.skin.damping_dissipation if self.dynamic else 0.0
        ext["W_max"] = max(ext["W_max"], abs(ext["W"]))
        return dict(external_work_mJ=ext["W"], **energies, kinetic_energy_mJ=kinetic, damping_dissipation_mJ=damping,
                    needle_kinetic_energy_mJ=self.impact.energy() if self.impact else 0.0, relaxed_kinetic_mJ=relaxed,
                    energy_residual_mJ=ext["W"] - sum(energies.values()) - kinetic - damping - relaxed)

    @property
    def largest_work(self) -> float:
        """The largest |work| of the run so far (mJ)."""
        return self.ext["W_max"]

    def state(self) -> dict:
        return dict(self.ext) if self.account is None else {**self.ext, "contact": self.account.state()}

    def load_state(self, state: dict) -> None:
        self.ext.update({key: state[key] for key in self.ext})
        if self.account is not None:
            self.account.load_state(state["contact"])


class Kinematics(Quantity):
    """How the step was taken ("static", "dynamic", or a hybrid step's kind), the needle's speed (mm/s) and the
    skin's axial momentum (N s, whole body)."""

    def __init__(self, problem: Problem, analysis: str, skin, motion, hybrid=None, impact=None):
        self.k, self.analysis, self.skin, self.motion = problem.model.replicas, analysis, skin, motion
        self.hybrid, self.impact = hybrid, impact

    def columns(self) -> list[str]:
        return ["step_kind", "needle_velocity_mm_per_s", "skin_momentum_N_s"]

    def measure(self, step: Step, row: dict) -> dict:
        dynamic = self.analysis != "quasi-static"  # a hybrid run's skin stepper is at rest after a static step
        kind = self.hybrid.kind if self.hybrid else ("dynamic" if self.analysis == "dynamic" else "static")
        v = self.impact.v if self.impact is not None else self.motion.velocity(step.t_eval)
        return dict(step_kind=kind, needle_velocity_mm_per_s=v,
                    skin_momentum_N_s=self.k * self.skin.momentum() if dynamic else 0.0)


class Effort(Quantity):
    """The step's Newton iterations (of the attempt kept, and of the attempts not kept: those that failed and were cut
    back, and those taken again shorter to land on an event, :mod:`skinfem.stepping`), Krylov
    iterations, cut-backs and the contact multiplier's Uzawa passes (solves after the first in the attempt kept), its
    size (s) and the wall time since the run began (s; a resumed run's continues from its checkpoint's). Accumulates
    the run's totals (its state)."""

    def __init__(self, t_start: float):
        self.t_start = t_start
        self.totals = dict(newton=0, krylov=0, cutbacks=0, failed_newton=0)

    def wall(self) -> float:
        """The run's wall time so far (s), the earlier processes' up to the checkpoint a resumed run started from
        included."""
        return time.perf_counter() - self.t_start

    def columns(self) -> list[str]:
        return ["newton_iterations", "krylov_iterations", "cutbacks", "failed_newton_iterations", "contact_passes",
                "dt_s", "wall_s"]

    def measure(self, step: Step, row: dict) -> dict:
        info = step.info
        self.totals["newton"] += info.newton
        self.totals["krylov"] += info.krylov
        self.totals["cutbacks"] += info.cutbacks
        self.totals["failed_newton"] += info.failed_newton
        return dict(newton_iterations=info.newton, krylov_iterations=info.krylov, cutbacks=info.cutbacks,
                    failed_newton_iterations=info.failed_newton, contact_passes=info.passes, dt_s=info.dt,
                    wall_s=self.wall())

    def state(self) -> dict:
        return dict(self.totals, wall=self.wall())

    def load_state(self, state: dict) -> None:
        state = dict(state)
        self.t_start -= float(state.pop("wall", 0.0))
        state.setdefault("failed_newton", float("nan"))  # a checkpoint from before they were counted: unknown
        self.totals.update(state)
