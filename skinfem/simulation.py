"""Wire a validated scene to a run: mesh -> problem -> stepper -> outputs.

``run(scene, out)`` writes into ``out``: ``scene.toml`` (resolved scene), ``history.csv``, ``fields.xdmf``,
``force_depth.png``, ``deformed.png``. A run whose stepper cannot go on raises :class:`RunError` after closing
every file, so what was written stays readable.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import basix
import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from mpi4py import MPI

from . import checkpoint as checkpoints
from . import events as puncture_events
from . import linear
from . import mesh as meshing
from . import regime as regimes
from . import summary as summaries
from .assembly import assemble_scalar, assemble_vector
from .hybrid import DynamicRelaxation, QuasiStaticWithSnaps, Relaxation
from .impact import NeedleImpact
from .newmark import GeneralizedAlpha
from .output import Fields, History, OutputError, energy_plot, force_depth_plot
from .output import prepare as prepare_output
from .preflight import preflight
from .preflight import warnings as preflight_warnings
from .problem import Problem
from .progress import Progress
from .quasistatic import QuasiStatic
from .stepping import Stepper, SteppingError, TimeControl


class RunError(RuntimeError):
    """A run that stopped before its end time; the history up to ``t`` is in the output folder and in
    ``result`` (a :class:`RunResult`)."""

    def __init__(self, message: str, result: "RunResult"):
        super().__init__(message)
        self.result = result


@dataclass
class RunResult:
    rows: list[dict]
    dofs: int
    steps: int
    newton: int
    krylov: int
    cutbacks: int
    wall: float
    out: Path | None
    events: list = field(default_factory=list)  # skinfem.events.Event of the history
    regime: object = None  # skinfem.regime.Regime: the analysis used and why
    stop_reason: str = ""  # why a run ended before its end time without failing (impact: rebound, depth)

    @property
    def events_by_name(self) -> dict:
        """The history's events (:class:`skinfem.events.Event`) by name; an event that did not happen is absent."""
        return {e.name: e for e in self.events}

    @property
    def history(self) -> dict[str, np.ndarray]:
        """The history as columns: name (with its unit) -> one value per accepted step (numbers as float arrays)."""
        if not self.rows:
            return {}
        cols = {}
        for key in self.rows[0]:
            values = [r[key] for r in self.rows]
            numeric = all(isinstance(v, (int, float)) for v in values)
            cols[key] = np.asarray(values, dtype=float) if numeric else np.asarray(values, dtype=object)
        return cols

    def plot(self, y: str = "reaction_force_N", x: str = "needle_travel_mm", ax=None):
        """Plot column ``y`` against column ``x`` (lengths in um, forces in mN), the events marked; returns the
        matplotlib axis (a new figure unless ``ax`` is given)."""
        import matplotlib.pyplot as plt

        h = self.history
        for key in (x, y):
            if key not in h:
                raise KeyError(f"{key!r} is not a history column (columns: {', '.join(h)})")
        scale = lambda k: (1e3, k.replace("_mm", " (um)").replace("_N", " (mN)"))  # noqa: E731
        (sx, lx), (sy, ly) = (scale(k) if k.endswith(("_mm", "_N")) else (1.0, k) for k in (x, y))
        if ax is None:
            ax = plt.subplots(figsize=(5.5, 3.6))[1]
        ax.plot(h[x] * sx, h[y] * sy, "o-", ms=2)
        for e in self.events:
            if x == "needle_travel_mm":
                ax.axvline(e.needle_travel_mm * sx, color="C3", ls="--", lw=0.8)
                ax.text(e.needle_travel_mm * sx, ax.get_ylim()[1], e.name, rotation=90, fontsize=7, va="top",
                        ha="right")
        ax.set_xlabel(lx.replace("_", " "))
        ax.set_ylabel(ly.replace("_", " "))
        ax.grid(alpha=0.3)
        return ax


class Monitor:
    """Evaluates the reported quantities of a converged step."""

    def __init__(self, problem: Problem, w):
        self.p = problem
        msh = problem.model.mesh
        self.force = dolfinx.fem.form(problem.force_form(w))
        self.area = dolfinx.fem.form(problem.contact_area_form(w))
        backed = problem.scene.needle.backing_radius_mm is not None
        self.backing = dolfinx.fem.form(problem.backing_force_form(w)) if backed else None
        v = ufl.TestFunction(problem.V)
        f_int = ufl.derivative(problem.elastic_energy(problem.u), problem.u, v)
        if problem.cracks:
            f_int = f_int + problem.cohesive_work(problem.u, v)
        self.f_int = dolfinx.fem.form(f_int)
        self.elastic = dolfinx.fem.form(problem.elastic_energy(w))
        self.penalty = dolfinx.fem.form(problem.contact_energy(w))
        self.cohesive = [tuple(dolfinx.fem.form(f) for f in c.energy_forms(w)) for c in problem.cracks]
        self.failed = [dolfinx.fem.form(c.failed_area_form()) for c in problem.cracks]
        self.hole = (dolfinx.fem.form(problem.erosion.exposed(problem.w) * problem.dS_exposed)  # walls and floor
                     if problem.erosion is not None else None)
        self.f_vec = dolfinx.fem.petsc.create_vector(self.f_int)
        Vz = problem.V.sub(problem.axis)
        fdim = msh.topology.dim - 1
        dofs = dolfinx.fem.locate_dofs_topological(Vz, fdim, problem.fixed_facets)
        nown = problem.V.dofmap.index_map.size_local * problem.V.dofmap.index_map_bs
        # a dof owned here may lie on fixed facets only another rank holds: mark on every rank, gather at the owner
        marker = dolfinx.fem.Function(problem.V)
        marker.x.array[dofs] = 1.0
        marker.x.scatter_reverse(dolfinx.la.InsertMode.add)
        self.fixed_z = np.flatnonzero(marker.x.array[:nown] > 0.0).astype(np.int32)
        cell = msh.basix_cell()
        pts, _ = basix.make_quadrature(cell, problem.stress_points_degree)
        vms, J = problem.stress_expression(w)
        self.vm_exprs = [dolfinx.fem.Expression(vm, pts) for vm in vms]
        self.J_expr = dolfinx.fem.Expression(J, pts)
        ncell = msh.topology.index_map(msh.topology.dim).size_local
        self.layer_cells = [c[c < ncell].astype(np.int32) for c in
                            (problem.model.layer_cells(i) for i in range(len(problem.layers)))]
        self.ncell = ncell

    def stresses(self):
        """(max von Mises per layer, per-cell mean von Mises, min det F) over this rank's cells, reduced."""
        comm = self.p.model.mesh.comm
        msh = self.p.model.mesh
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
        return vmax, vm_cells, comm.allreduce(jmin, op=MPI.MIN)

    def energies(self) -> dict[str, float]:
        """Energies of the modelled part (mJ): strain, contact penalty, cohesive (stored, dissipated)."""
        e = dict(elastic_energy_mJ=assemble_scalar(self.elastic), contact_energy_mJ=assemble_scalar(self.penalty),
                 cohesive_stored_mJ=0.0, cohesive_dissipation_mJ=0.0)
        for diss, stored in self.cohesive:
            e["cohesive_dissipation_mJ"] += assemble_scalar(diss)
            e["cohesive_stored_mJ"] += assemble_scalar(stored)
        e["eroded_energy_mJ"] = self.p.erosion.eroded_energy if self.p.erosion is not None else 0.0
        e["friction_dissipation_mJ"] = self.p.friction.dissipated if self.p.friction is not None else 0.0
        return e

    def crack(self, w, tip_height: float) -> dict[str, float]:
        """Crack extent (mm below the undeformed surface): cracked (past the onset) from the surface down to,
        deepest failed and deepest damaged node, over every crack plane (0 without cracks); farthest damaged node
        from the axis (mm); crack area (mm^2): the traction-free part; the crack's lead (mm): how far below the
        needle tip (at ``tip_height``, mm) the front of its cohesive zone on the path is now (< 0: above the tip,
        the tip presses on uncracked skin; nan without a symmetry-plane crack)."""
        comm = self.p.model.mesh.comm
        # the crack surface of the whole body: each modelled face is half of its crack plane's (the plane-strain
        # slab and the half model hold a whole crack face: replicas 2; a quarter holds half of each: replicas 4)
        area = 0.5 * self.p.model.replicas * sum(assemble_scalar(f) for f in self.failed)
        if self.hole is not None:  # the hole's walls and floor: the whole crack surface (x2 for the strip's mirror)
            area += self.p.model.replicas * assemble_scalar(self.hole)
        out = dict(crack_area_mm2=area, crack_through_mm=0.0, crack_failed_depth_mm=0.0, crack_damaged_depth_mm=0.0,
                   crack_damaged_radius_mm=0.0, crack_lead_mm=np.nan)
        tol = 0.1 * self.p.scene.mesh.h_path
        for c in self.p.cracks:
            d = c.depths(comm, self.p.pressed(c, w, tol), path_radius=self.p.scene.needle.tip_radius_mm)
            out["crack_through_mm"] = max(out["crack_through_mm"], d[0])
            out["crack_failed_depth_mm"] = max(out["crack_failed_depth_mm"], d[1])
            out["crack_damaged_depth_mm"] = max(out["crack_damaged_depth_mm"], d[2])
            out["crack_damaged_radius_mm"] = max(out["crack_damaged_radius_mm"], c.reach(comm))
            lead = tip_height - c.front_height(comm, w, path_radius=self.p.scene.needle.tip_radius_mm)
            if np.isfinite(lead):  # not if this plane's path has no intact node left
                out["crack_lead_mm"] = float(np.fmax(out["crack_lead_mm"], lead))
        if self.p.erosion is not None:  # an eroded cell is a failed one: no softening zone to report apart
            through, deepest, radius = self.p.erosion.depths()
            out.update(crack_through_mm=through, crack_failed_depth_mm=deepest, crack_damaged_depth_mm=deepest,
                       crack_damaged_radius_mm=radius)
        return out

    def support_reaction(self) -> float:
        """Axial force of the fixed supports on the skin (N); balances the needle force at equilibrium."""
        assemble_vector(self.f_vec, self.f_int)
        local = float(self.f_vec.array_r[self.fixed_z].sum())
        return self.p.model.mesh.comm.allreduce(local, op=MPI.SUM)


def time_control(scene) -> TimeControl:
    s, end = scene.solver, scene.motion.end_time
    dt0 = s.dt_initial_s or end / 25.0
    dt_max = s.dt_max_s or end / 10.0
    if s.max_travel_per_step_mm is not None:  # the step bound in travel, at the needle's full speed
        dt_max = min(dt_max, s.max_travel_per_step_mm / scene.motion.speed)
        dt0 = min(dt0, dt_max)
    outs = []
    if scene.output.interval_s:
        outs = list(np.arange(scene.output.interval_s, end * (1 + 1e-12), scene.output.interval_s))
    return TimeControl(end=end, dt_initial=dt0, dt_min=s.dt_min_s, dt_max=dt_max, max_cutbacks=s.max_cutbacks,
                       easy_iterations=s.easy_iterations, recall=s.recall_snap_step, output_times=outs)


@dataclass(frozen=True)
class Steppers:
    """The steppers of a run by role: the one that is run, the skin's own (quasi-static or generalized-alpha), the
    displacement where forces balance, and the hybrid analysis or the impact drive when the run has one."""

    stepper: Stepper
    skin: Stepper
    balanced: dolfinx.fem.Function
    hybrid: QuasiStaticWithSnaps | None = None
    impact: NeedleImpact | None = None


def _steppers(scene, problem, analysis: str, linear_solver: linear.LinearSolver, say=None) -> Steppers:
    """The run's :class:`Steppers` for the scene's analysis and drive, with the chosen linear solver
    (:mod:`skinfem.linear`; its PETSc options under the scene's)."""
    sv, motion = scene.solver, scene.motion
    options = {**linear_solver.options, **sv.petsc_options}  # with friction the choice is LU or GMRES
    kw = dict(solver_options=options, rtol=sv.rtol, atol=sv.atol, max_it=sv.max_iterations,
              refactor_krylov=sv.refactor_krylov if linear_solver.reuse else None,
              work=problem.work, history=problem.update_history)
    if analysis in ("quasi-static", "hybrid"):
        static = QuasiStatic(problem.u, problem.energy, problem.bcs, problem.set_time, load=motion.travel, **kw)
        if analysis == "quasi-static":
            return Steppers(static, static, problem.u)
    impact = motion.drive == "impact"
    set_time = (lambda t: problem.set_time(t, move_needle=False)) if impact else problem.set_time
    skin = GeneralizedAlpha(problem.u, problem.energy, problem.mass, problem.bcs, set_time, scheme=sv.scheme,
                            rho_inf=sv.rho_infinity, damping=problem.damping, momentum=problem.momentum_form, **kw)
    if analysis == "hybrid":
        relax: Relaxation | DynamicRelaxation | None = None
        if sv.snap == "relaxation":
            layers = scene.skin.layers
            rho, mu = min(x.density_t_per_mm3 for x in layers), max(x.shear_modulus for x in layers)
            tau0 = rho * scene.mesh.h_tip**2 / mu  # the smallest elements: the tip zone, or the path
            relax = Relaxation(problem.u, problem.energy, problem.mass, problem.bcs, tau0, log=say,
                               **{k: v for k, v in kw.items() if k != "history"})
        elif sv.snap == "dynamic-relaxation":
            relax = DynamicRelaxation(log=say)
        eroding = problem.erosion is not None
        force = dolfinx.fem.form(problem.force_form(problem.u)) if eroding else None
        loaded = (lambda: problem.model.replicas * assemble_scalar(force)) if eroding else None
        stepper = QuasiStaticWithSnaps(static, skin, relax, settle=problem.erode if eroding else None,
                                       keep=problem.keep_erosion if eroding else None, force=loaded)
        return Steppers(stepper, skin, stepper.u_report, hybrid=stepper)
    if not impact:
        return Steppers(skin, skin, skin.u_alpha_out)
    force = dolfinx.fem.form(problem.force_form(skin.u_alpha))
    k = problem.model.replicas  # the needle is whole; the model holds 1/k of the skin
    impact_stepper = NeedleImpact(skin, problem.place_needle, lambda: k * assemble_scalar(force), motion.needle_mass,
                                  motion.impact_velocity_mm_per_s, motion.drive_force_N)
    return Steppers(impact_stepper, skin, skin.u_alpha_out, impact=impact_stepper)


def run(scene, out: str | Path | None = None, comm: MPI.Comm = MPI.COMM_WORLD, log=None,
        overwrite: bool = False, force: bool = False, resume: bool = False, quiet: bool = False) -> RunResult:
    """Run ``scene``; write outputs into ``out`` (None: compute only, return the history rows). Before any mesh is
    built: the PETSc options and the cost budget (:func:`skinfem.preflight.preflight`, ``force`` to exceed it;
    :class:`skinfem.scene.SceneError`), and the output folder: one that already holds files is refused
    (:class:`skinfem.output.OutputError`) unless ``overwrite``, which empties it first. ``resume``: continue the
    run in ``out`` from its last checkpoint (:mod:`skinfem.checkpoint`; the same scene, any number of ranks); the
    history and fields written after that checkpoint are replaced. Progress (:mod:`skinfem.progress`): a live line
    on a terminal, a line per step otherwise, none with ``quiet``; ``log`` (a function of a message) takes every
    message instead, the step lines included."""
    t_start = time.perf_counter()
    preflight(scene, force)
    say = log or (lambda msg: print(msg, flush=True) if comm.rank == 0 else None)
    out = Path(out) if out is not None else None
    regime = regimes.estimate(scene)
    if resume and out is None:
        raise ValueError("resume needs the output folder of the run")
    if out is not None and not resume:
        prepare_output(out, comm, overwrite)
        _on_every_rank(comm, lambda: ((out / "scene.toml").write_text(scene.to_toml()),
                                      (out / "analysis.txt").write_text(regime.describe())), rank0=True)
    say("skinfem: " + regime.describe().rstrip())
    for note in preflight_warnings(scene):
        say("skinfem: warning: " + note)
    model = meshing.build(scene, comm)
    problem = Problem(scene, model)
    dofs = problem.V.dofmap.index_map.size_global * problem.V.dofmap.index_map_bs
    motion = scene.motion
    analysis = regime.analysis
    linear_solver = linear.choose(scene.solver.linear_solver, dofs, problem.gdim, problem.symmetric,
                                  dict(scene.solver.petsc_options), factorisation=scene.solver.factorisation)
    say("skinfem: " + linear_solver.describe().rstrip())
    if out is not None and not resume:
        _on_every_rank(comm, lambda: _append(out / "analysis.txt", linear_solver.describe()), rank0=True)
    steppers = _steppers(scene, problem, analysis, linear_solver, say)
    stepper, skin, w = steppers.stepper, steppers.skin, steppers.balanced
    impact, hybrid = steppers.impact, steppers.hybrid
    monitor = Monitor(problem, w)
    names = problem.model.layer_names
    columns = (["time_s", "balance_time_s", "needle_travel_mm", "needle_depth_mm", "reaction_force_N",
                "support_reaction_N", "friction_force_N", "backing_force_N", "contact_area_mm2",
                "max_penetration_mm", "tip_below_deformed_surface_mm", "surface_dimple_mm", "tip_layer"]
               + [f"max_von_mises_MPa_{n}" for n in names]
               + ["min_det_F", "crack_area_mm2", "crack_through_mm", "crack_failed_depth_mm", "crack_damaged_depth_mm",
                  "crack_damaged_radius_mm", "crack_lead_mm",
                  "external_work_mJ", "elastic_energy_mJ", "contact_energy_mJ", "cohesive_stored_mJ",
                  "cohesive_dissipation_mJ", "eroded_energy_mJ", "friction_dissipation_mJ", "kinetic_energy_mJ",
                  "damping_dissipation_mJ",
                  "needle_kinetic_energy_mJ", "relaxed_kinetic_mJ", "energy_residual_mJ", "step_kind",
                  "needle_velocity_mm_per_s",
                  "skin_momentum_N_s", "newton_iterations", "krylov_iterations", "cutbacks", "dt_s", "wall_s"])
    totals = dict(newton=0, krylov=0, cutbacks=0)
    last_vm = [None]
    ext = dict(W=0.0, travel=0.0, force=0.0)  # external work by trapezoids of force x travel
    bottoms = scene.skin.layer_bottoms_mm
    layer_bottoms = list(zip(names, bottoms))  # each layer's cut-through and tip entry (events)
    # the crack's edge nodes are held by the symmetry condition outside it: within one element counts as reached
    edge = (scene.cohesive.radius_mm - meshing.size_field(scene)(scene.cohesive.radius_mm, 0.0, 0.0)
            if scene.skin.dim == 3 else None)
    mesh_print = checkpoints.fingerprint(model.mesh)
    start: dict = dict(t0=0.0, dt0=None, n0=0)
    rows: list[dict] = []
    fields_kept = 0
    if resume:  # the state of the last checkpoint, and the outputs up to it
        assert out is not None
        template = {"stepper": stepper.state(), "problem": problem.state()}
        state, meta = checkpoints.read(out / "checkpoint", comm, mesh_print, {**template, "loop": {}, "ext": {},
                                                                              "totals": {}, "rows": "",
                                                                              "fields_written": 0})
        stepper.load_state(state["stepper"])
        problem.load_state(state["problem"])
        ext.update(state["ext"])
        totals.update(state["totals"])
        rows, fields_kept = json.loads(state["rows"]), int(state["fields_written"])
        start = dict(t0=float(state["loop"]["t"]), dt0=float(state["loop"]["dt"]), n0=int(state["loop"]["n"]),
                     hold0=int(state["loop"].get("hold", 0)), recall0=float(state["loop"].get("recall", 0.0)))
        say(f"skinfem: resuming {out} from its checkpoint at step {start['n0']}, t = {start['t0']:.6g} s")
    history = History(out / "history.csv", columns, comm, rows) if out is not None else _Memory(columns)
    fields = Fields(out / "fields.xdmf", problem, fields_kept) if (out is not None and scene.output.xdmf) else None
    say(f"skinfem: {scene.skin.model} model, {dofs} DOFs, P{scene.mesh.degree}, {analysis}"
        f"{', impact' if impact else ''}, penalty {scene.penalty():.3g} N/mm^3, to t = {motion.end_time:.4g} s")
    clock = dict(last=time.perf_counter())
    progress = Progress(motion.end_time, comm.rank, quiet, t0=start["t0"])

    def checkpoint(info) -> None:
        """Write the run's state if the scene's checkpoint interval (steps or wall seconds) has passed."""
        every, wall = scene.output.checkpoint_steps, scene.output.checkpoint_wall_s
        due = (every > 0 and info.step % every == 0) or (wall is not None
                                                          and time.perf_counter() - clock["last"] >= wall)
        if out is None or not comm.allreduce(due, op=MPI.LOR):
            return
        state = {"loop": {"t": info.time, "dt": info.dt_next, "n": info.step, "hold": info.hold_next,
                          "recall": info.recall_next},
                 "stepper": stepper.state(),
                 "problem": problem.state(), "ext": dict(ext), "totals": dict(totals),
                 "rows": json.dumps(history.rows), "fields_written": fields.count if fields is not None else 0}
        _on_every_rank(comm, lambda: checkpoints.write(Path(out) / "checkpoint", comm, info.step, info.time, state,
                                                       mesh_print))
        clock["last"] = time.perf_counter()

    def on_step(info):
        af = 0.0 if analysis == "quasi-static" else (hybrid or skin).af
        t_eval = info.time - af * info.dt
        travel = problem.travel  # where the needle was for the accepted solve (the alpha-level if dynamic)
        vmax, vm_cells, jmin = monitor.stresses()
        k = model.replicas  # report the whole needle's force, not the modelled part's
        row = dict(time_s=info.time, balance_time_s=t_eval, needle_travel_mm=travel,
                   needle_depth_mm=travel - scene.needle.initial_gap_mm,
                   reaction_force_N=k * assemble_scalar(monitor.force),
                   support_reaction_N=k * monitor.support_reaction(),
                   contact_area_mm2=k * assemble_scalar(monitor.area),
                   friction_force_N=k * problem.friction.force(w) if problem.friction is not None else 0.0,
                   backing_force_N=k * assemble_scalar(monitor.backing) if monitor.backing is not None else 0.0,
                   max_penetration_mm=problem.max_penetration(w))
        rim, material = problem.surface_and_tip(w)
        tip_z = scene.needle.initial_gap_mm - travel
        row.update(tip_below_deformed_surface_mm=rim - tip_z, surface_dimple_mm=-rim)
        row["tip_layer"] = ("above" if rim - tip_z <= 0 or not np.isfinite(material)
                            else names[min(int(np.searchsorted(bottoms, material)), len(names) - 1)])
        row.update({f"max_von_mises_MPa_{n}": v for n, v in zip(names, vmax)})
        row.update(min_det_F=jmin, **monitor.crack(w, tip_z))
        loaded = hybrid.loaded_force if hybrid and hybrid.loaded_force is not None else row["reaction_force_N"]
        ext["W"] += 0.5 * (ext["force"] + loaded) * (travel - ext["travel"])
        ext["travel"], ext["force"] = travel, row["reaction_force_N"]
        energies = {key: k * val for key, val in monitor.energies().items()}
        dynamic = analysis != "quasi-static"  # a hybrid run's skin stepper is at rest after a quasi-static step
        relaxed = k * hybrid.relaxed_kinetic if hybrid else 0.0
        kinetic = k * assemble_scalar(skin.kinetic_form) if dynamic else 0.0
        damping = k * skin.damping_dissipation if dynamic else 0.0
        v_needle = impact.v if impact is not None else motion.velocity(t_eval)
        row.update(external_work_mJ=ext["W"], **energies, kinetic_energy_mJ=kinetic, damping_dissipation_mJ=damping,
                   needle_kinetic_energy_mJ=impact.energy() if impact else 0.0, relaxed_kinetic_mJ=relaxed,
                   energy_residual_mJ=ext["W"] - sum(energies.values()) - kinetic - damping - relaxed,
                   step_kind=hybrid.kind if hybrid else ("dynamic" if analysis == "dynamic" else "static"),
                   needle_velocity_mm_per_s=v_needle, skin_momentum_N_s=k * skin.momentum() if dynamic else 0.0)
        row.update(newton_iterations=info.newton, krylov_iterations=info.krylov,
                   cutbacks=info.cutbacks, dt_s=info.dt, wall_s=time.perf_counter() - t_start)
        _on_every_rank(comm, lambda: history.append(row))
        if out is not None and problem.fracture:  # events.csv as they happen
            now = puncture_events.detect(history.rows, scene.skin.layers[0].thickness_mm, edge, names[0],
                                           layer_bottoms)
            _on_every_rank(comm, lambda: puncture_events.write(now, out / "events.csv"), rank0=True)
        for k in totals:
            totals[k] += {"newton": info.newton, "krylov": info.krylov, "cutbacks": info.cutbacks}[k]
        last_vm[0] = vm_cells
        if fields is not None and info.output:
            _on_every_rank(comm, lambda: fields.write(info.time, problem.u, vm_cells))
        if out is not None and scene.output.animation and info.output and comm.size == 1:
            frames = out / "frames"
            frames.mkdir(exist_ok=True)
            _render(problem, vm_cells, frames / f"frame_{info.step:06d}.png",
                    f"{scene.title}: travel {travel * 1e3:.0f} um", say, final_window=True)
        crack = f"  cracked to {row['crack_through_mm'] * 1e3:6.1f} um" if problem.fracture else ""
        line = (f"  step {info.step:4d}  t = {info.time:.5g} s  depth = {row['needle_depth_mm'] * 1e3:7.2f} um  "
                f"F = {row['reaction_force_N'] * 1e3:9.4f} mN{crack}  Newton {info.newton}  cutbacks {info.cutbacks}"
                f"{'  ' + hybrid.kind if hybrid and hybrid.kind != 'static' else ''}")
        if log is not None:
            say(line)
        else:
            progress.step(info, travel, row["reaction_force_N"], line)
        ext["W_max"] = max(ext.get("W_max", 0.0), abs(ext["W"]))
        check_state(row, scene, bool(problem.visco), info, ext["W_max"], problem.deepest_inside)
        checkpoint(info)
        if impact is not None:
            if travel >= motion.final_depth_mm:
                return f"the needle reached motion.final_depth_mm = {motion.final_depth_mm} mm"
            if impact.v < 0.0 and row["needle_depth_mm"] < 0.0 and row["reaction_force_N"] == 0.0:
                return "the needle rebounded clear of the skin"
        return ""

    failure = None
    try:
        stepper.run(time_control(scene), on_step, constraint=problem.multiplier, **start)
        progress.close()
    except SteppingError as err:
        failure = err
    except OutputError as err:  # the disk: stop, keep what was written, say so
        history.close()
        t_last = history.rows[-1]["time_s"] if history.rows else 0.0
        raise RunError(f"run stopped at t = {t_last:.6g} s: {err}; the history and fields written "
                       f"before are readable", RunResult(history.rows, dofs, len(history.rows), totals["newton"],
                                                          totals["krylov"], totals["cutbacks"],
                                                          time.perf_counter() - t_start, out)) from None
    finally:
        progress.close()
        history.close()
        if fields is not None:
            try:
                fields.close()
            except RuntimeError:
                pass
    rows = history.rows
    found = puncture_events.detect(rows, scene.skin.layers[0].thickness_mm, edge, names[0], layer_bottoms)
    if problem.fracture and found:  # events.csv and the summary are for runs that can puncture
        if out is not None and comm.rank == 0:
            puncture_events.write(found, out / "events.csv")
        say("skinfem: events\n" + puncture_events.summary(found, names[0]))
    if out is not None and rows and comm.rank == 0 and scene.output.plots:
        force_depth_plot(rows, out / "force_depth.png", scene.title)
        energy_plot(rows, out / "energy.png", scene.title)
    if out is not None and rows and scene.output.render and last_vm[0] is not None:
        _render(problem, last_vm[0], out / "deformed.png", scene.title, say)
    if out is not None and scene.output.animation and comm.size == 1 and (out / "frames").is_dir():
        _animate(out / "frames", out / "insertion.gif", say)
    result = RunResult(rows, dofs, len(rows), totals["newton"], totals["krylov"], totals["cutbacks"],
                       time.perf_counter() - t_start, out, found, regime, stepper.stop_reason)
    if rows:
        viscous = " (with a Prony series the residual also holds the viscous work: elastic energy is the " \
                  "instantaneous Ogden energy)" if problem.visco else ""
        say("skinfem: " + energy_balance(rows) + viscous)
        if (note := residual_warning(rows, bool(problem.visco))):
            say("skinfem: warning: " + note)
        summary = summaries.summarise(scene, rows, found, result.wall, dofs, totals["newton"], energy_balance(rows))
        if out is not None:
            _on_every_rank(comm, lambda: (out / "summary.md").write_text(summaries.markdown(summary)), rank0=True)
        say(summaries.log_block(summary))
    if failure is not None:
        where = f"; history up to t = {failure.t:.6g} s is in {out}" if out is not None else ""
        raise RunError(f"run stopped at t = {failure.t:.6g} s (depth "
                       f"{(problem.travel - scene.needle.initial_gap_mm) * 1e3:.2f} um): "
                       f"{failure}{where}", result) from failure
    ended = f" ({result.stop_reason})" if result.stop_reason else ""
    snaps = f", {hybrid.snaps} steps quasi-static Newton could not take" if hybrid else ""
    say(f"skinfem: done{ended}, {len(rows)} steps, {totals['newton']} Newton iterations, {totals['cutbacks']} "
        f"cutbacks{snaps}, {result.wall:.1f} s")
    return result


def _on_every_rank(comm: MPI.Comm, write, rank0: bool = False) -> None:
    """Call ``write`` (on rank 0 only with ``rank0``); a file error on any rank becomes the same
    :class:`OutputError` on every rank (no rank is left waiting in the next collective call)."""
    message = ""
    if comm.rank == 0 or not rank0:
        try:
            write()
        except (OSError, RuntimeError) as err:
            message = f"writing the outputs failed on rank {comm.rank}: {getattr(err, 'strerror', None) or err}"
    found = [m for m in comm.allgather(message) if m]
    if found:
        raise OutputError(found[0])


#: A step whose penalty penetration exceeds this fraction of the tip radius has let the needle through the surface.
PIERCED = 0.25
#: Energy created beyond this fraction of the largest work (the residual is numerical dissipation, >= 0): broken.
CREATED = 0.5


def check_state(row: dict, scene, viscous: bool, info, W: float, where=None) -> None:
    """Stop a run whose state is no longer a solution of the model, though Newton converged: the needle pierced
    the penalty surface (``where``: the deepest node's reference position, mm), or the energy balance shows energy
    created beyond half the largest work W (mJ) so far (raises SteppingError, naming which)."""
    R = scene.needle.tip_radius_mm
    msg = ""
    if row["max_penetration_mm"] > PIERCED * R:
        at = "" if where is None else f" at the node ({', '.join(f'{1e3 * c:.4g}' for c in where)}) um of the reference"
        msg = (f"the needle pierced the contact surface{at}: penetration {row['max_penetration_mm'] * 1e3:.3g} um > "
               f"{PIERCED:g} x tip radius (penalty {scene.penalty():.3g} N/mm^3 too soft for the surface's "
               f"deformation here; raise contact.penalty_factor, or enforce the contact by "
               f"contact.enforcement = 'augmented-lagrangian': refining raises the penalty only as 1/h)")
    if not viscous and W > 0 and row["energy_residual_mJ"] < -CREATED * W:
        msg = (f"energy created: residual {row['energy_residual_mJ']:.3g} mJ against the largest work {W:.3g} mJ "
               f"(kinetic {row['kinetic_energy_mJ']:.3g} mJ)")
    if msg:
        raise SteppingError(msg, info.time, info.dt, msg)


def run_or_stop(scene, out=None, log=None) -> tuple[RunResult, str]:
    """Run ``scene``; (result, status): status is "completed", or where and why the run stopped (its history up to
    there is in the result), for studies and benchmarks that report a stopped variant instead of failing."""
    try:
        return run(scene, out, log=log), "completed"
    except RunError as err:
        return err.result, str(err).split(":")[0]


ENERGY_TERMS = ("elastic_energy_mJ", "contact_energy_mJ", "cohesive_stored_mJ", "cohesive_dissipation_mJ",
                "eroded_energy_mJ", "friction_dissipation_mJ",
                "kinetic_energy_mJ", "damping_dissipation_mJ", "relaxed_kinetic_mJ")


def energy_balance(rows: list[dict]) -> str:
    """The energy audit of the last history row in words: work = stored + dissipated + kinetic + residual (mJ),
    the residual also as a share of the largest work of the run (an impact gives its work back on rebound)."""
    row = rows[-1]
    W, W_max = row["external_work_mJ"], max(abs(r["external_work_mJ"]) for r in rows)
    terms = " + ".join(f"{row[k]:.4g} {k.removesuffix('_mJ').replace('_', ' ')}" for k in ENERGY_TERMS if row[k])
    R = row["energy_residual_mJ"]
    share = f" ({100 * R / W_max:.2g} % of the largest work)" if W_max else ""
    return f"energy at t = {row['time_s']:.4g} s: work {W:.4g} mJ = {terms or '0'} + residual {R:.3g}{share}"


#: The energy residual a converged run should stay within, as a share of its largest work (see the docs).
ACCEPTABLE_RESIDUAL = 0.05


def residual_warning(rows: list[dict], viscous: bool) -> str:
    """A warning when the energy residual is beyond ACCEPTABLE_RESIDUAL of the largest work ('' if not)."""
    W_max = max(abs(r["external_work_mJ"]) for r in rows)
    R = rows[-1]["energy_residual_mJ"]
    if viscous or W_max == 0 or abs(R) <= ACCEPTABLE_RESIDUAL * W_max:
        return ""
    return (f"the energy residual is {100 * R / W_max:.2g} % of the largest work, beyond the "
            f"{100 * ACCEPTABLE_RESIDUAL:.0f} % a converged run keeps: it holds the numerical dissipation of snaps "
            "(generalized-alpha damping, the kinetic energy relaxation removes) and of steps too long for the "
            "trapezoidal work; shorter steps (solver.dt_max_s, solver.max_travel_per_step_mm) shrink it")


class _Memory:
    def __init__(self, columns):
        self.rows = []

    def append(self, row):
        self.rows.append(row)

    def close(self):
        pass


def _append(path: Path, text: str) -> None:
    with open(path, "a") as f:
        f.write(text)


def _animate(frames: Path, gif: Path, say) -> None:
    """insertion.gif from the frames of the field outputs (5 frames a second)."""
    from PIL import Image

    paths = sorted(frames.glob("frame_*.png"))
    if not paths:
        return
    images = [Image.open(p).convert("P", palette=Image.Palette.ADAPTIVE) for p in paths]
    images[0].save(gif, save_all=True, append_images=images[1:], duration=200, loop=0)
    say(f"skinfem: {gif.name}: {len(images)} frames")


def _render(problem, vm_cells, path, title, say, final_window: bool = False) -> None:
    """deformed.png: the deformed skin as a full cross-section through the needle axis (:mod:`skinfem.render`);
    ``final_window``: framed for the run's final travel (the frames of an animation keep one frame)."""
    msh = problem.model.mesh
    if msh.comm.size > 1:
        say("skinfem: deformed.png is rendered by serial runs only (open fields.xdmf in ParaView)")
        return
    from .mesh import FACETS
    from .render import cross_section_png

    u1 = dolfinx.fem.Function(dolfinx.fem.functionspace(msh, ("Lagrange", 1, (msh.geometry.dim,))))
    u1.interpolate(problem.u)
    sc = problem.scene
    depth = -float(problem.tip.value)
    if final_window:
        depth = sc.motion.max_travel - sc.needle.initial_gap_mm
    size = min(sc.skin.radius_mm, max(4.0 * problem.shape.contact_radius_at(max(depth, 0.0)), 2.0 * depth) + 0.05)
    window = (size, min(sc.skin.depth_mm, 1.5 * size))
    pts = problem.shape.outline()
    outline = np.c_[pts[:, 0], pts[:, 1] + float(problem.tip.value)]
    outline = outline[(outline[:, 0] <= size) & (outline[:, 1] <= 0.3 * size)]
    plane = None
    if msh.geometry.dim == 3:  # the plane y = 0: a symmetry plane, or the half model's crack plane
        tags = problem.model.facet_tags
        plane = np.concatenate([tags.find(FACETS["sym_y"]), tags.find(FACETS["crack_y"])])
    alive = problem.erosion.cell_alive() if problem.erosion is not None else None
    try:
        cross_section_png(msh, u1, vm_cells, problem.layer_of_cell, path, title, window, outline, alive, plane)
    except Exception as err:  # a picture must not cost the run; say why it is missing
        say(f"skinfem: {path.name} not written: {err}")
    if msh.geometry.dim == 3 and not final_window:  # and the 3D view, mirrored to the whole skin
        from .render import deformed_png

        mirrors = {"quarter": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), "half": ((0.0, 1.0, 0.0),)}[sc.skin.model]
        try:
            deformed_png(u1, vm_cells, path.with_name(path.stem + "_3d.png"), title, mirrors=mirrors)
        except Exception as err:
            say(f"skinfem: {path.stem}_3d.png not written: {err}")
