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

import dolfinx
import dolfinx.fem.petsc
import numpy as np
from mpi4py import MPI

from . import checkpoint as checkpoints
from . import events as puncture_events
from . import linear, physics
from . import mesh as meshing
from . import regime as regimes
from . import summary as summaries
from .assembly import assemble_scalar, compile_form
from .erosion import ErosionOnset, FrontSettling
from .hybrid import DynamicRelaxation, QuasiStaticWithSnaps, Relaxation
from .impact import NeedleImpact
from .newmark import GeneralizedAlpha
from .output import Fields, History, OutputError, energy_plot, force_depth_plot
from .output import prepare as prepare_output
from .preflight import preflight
from .preflight import warnings as preflight_warnings
from .problem import Problem
from .progress import Progress
from .quantities import (ENERGY_TERMS, Clock, CrackExtent, Distortion, Effort, EnergyAudit, Kinematics, NeedleForces,
                         NeedleTravel, Registry, Step, Stresses, TipPosition)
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
    failed_newton: float = 0  # Newton iterations of the attempts not kept (not in ``newton``; NaN: not counted)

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
                       easy_iterations=s.easy_iterations, grow=s.step_growth, recall=s.recall_snap_step,
                       accelerate=s.cutback == "accelerating", output_times=outs)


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
              matrix_type=linear_solver.matrix_type,
              factor_type=linear_solver.factor_type, stall_iterations=sv.stall_iterations,
              line_search=sv.line_search, work=problem.work, history=problem.update_history)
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
        force = compile_form(problem.force_form(problem.u)) if eroding else None
        loaded = (lambda: problem.model.replicas * assemble_scalar(force)) if eroding else None
        settling = FrontSettling(problem.erosion, problem.energy) if problem.erosion is not None else None
        stepper = QuasiStaticWithSnaps(static, skin, relax, settling=settling, force=loaded)
        return Steppers(stepper, skin, stepper.u_report, hybrid=stepper)
    if not impact:
        return Steppers(skin, skin, skin.u_alpha_out)
    force = compile_form(problem.force_form(skin.u_alpha))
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
                                  dict(scene.solver.petsc_options), factorisation=scene.solver.factorisation,
                                  ranks=comm.size)
    say("skinfem: " + linear_solver.describe().rstrip())
    if out is not None and not resume:
        _on_every_rank(comm, lambda: _append(out / "analysis.txt", linear_solver.describe()), rank0=True)
    steppers = _steppers(scene, problem, analysis, linear_solver, say)
    stepper, skin, w = steppers.stepper, steppers.skin, steppers.balanced
    impact, hybrid = steppers.impact, steppers.hybrid
    names = problem.model.layer_names
    registry = Registry([Clock(), NeedleTravel(scene.needle.initial_gap_mm), NeedleForces(problem, w),
                         TipPosition(problem, w), Stresses(problem, w), Distortion(problem, w), CrackExtent(problem, w),
                         EnergyAudit(problem, w, analysis != "quasi-static", skin, hybrid, impact),
                         Kinematics(problem, analysis, skin, motion, hybrid, impact), Effort(t_start)])
    audit, effort, stresses = registry[EnergyAudit], registry[Effort], registry[Stresses]
    forces = registry[NeedleForces]
    totals = effort.totals  # the run's Newton, Krylov and cut-back counts (updated in place)
    layer_bottoms = list(zip(names, scene.skin.layer_bottoms_mm))  # each layer's cut-through and tip entry
    # the crack's edge nodes are held by the symmetry condition outside it: within one element counts as reached
    edge = (scene.cohesive.radius_mm - meshing.size_field(scene)(scene.cohesive.radius_mm, 0.0, 0.0)
            if scene.skin.dim == 3 else None)
    mesh_print = checkpoints.fingerprint(model.mesh)
    start: dict = dict(t0=0.0, dt0=None, n0=0)
    rows: list[dict] = []
    fields_kept = 0
    if resume:  # the state of the last checkpoint, and the outputs up to it
        assert out is not None
        template = {"stepper": stepper.state(), "problem": problem.state(), "ext": audit.state()}
        state, meta = checkpoints.read(out / "checkpoint", comm, mesh_print, {**template, "loop": {},
                                                                              "totals": {}, "rows": "",
                                                                              "fields_written": 0})
        stepper.load_state(state["stepper"])
        problem.load_state(state["problem"])
        audit.load_state(state["ext"])
        effort.load_state(state["totals"])
        rows, fields_kept = json.loads(state["rows"]), int(state["fields_written"])
        # a column added since the checkpoint was written was not recorded for its rows: NaN there, not a guess
        rows = [{c: row.get(c, np.nan) for c in registry.columns} for row in rows]
        start = dict(t0=float(state["loop"]["t"]), dt0=float(state["loop"]["dt"]), n0=int(state["loop"]["n"]),
                     hold0=int(state["loop"].get("hold", 0)), recall0=float(state["loop"].get("recall", 0.0)))
        say(f"skinfem: resuming {out} from its checkpoint at step {start['n0']}, t = {start['t0']:.6g} s")
    columns = registry.columns
    history = History(out / "history.csv", columns, comm, rows) if out is not None else _Memory(columns)
    fields = Fields(out / "fields.xdmf", problem, fields_kept) if (out is not None and scene.output.xdmf) else None
    say(f"skinfem: {scene.skin.model} model, {dofs} DOFs, P{scene.mesh.degree}, {analysis}"
        f"{', impact' if impact else ''}, penalty {physics.penalty(scene):.3g} N/mm^3, to t = {motion.end_time:.4g} s")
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
                 "problem": problem.state(), "ext": audit.state(), "totals": effort.state(),
                 "rows": json.dumps(history.rows), "fields_written": fields.count if fields is not None else 0}
        _on_every_rank(comm, lambda: checkpoints.write(Path(out) / "checkpoint", comm, info.step, info.time, state,
                                                       mesh_print))
        clock["last"] = time.perf_counter()

    def on_step(info):
        af = 0.0 if analysis == "quasi-static" else (hybrid or skin).af
        # the travel of the accepted solve: the alpha-level if dynamic
        check_multiplier(problem, w, history.rows[-1]["time_s"] if history.rows else 0.0, info.dt)
        row = registry.measure(Step(info, info.time - af * info.dt, problem.travel))
        travel = row["needle_travel_mm"]
        _on_every_rank(comm, lambda: history.append(row))
        if out is not None and problem.fracture:  # events.csv as they happen
            now = puncture_events.detect(history.rows, scene.skin.layers[0].thickness_mm, edge, names[0],
                                           layer_bottoms)
            _on_every_rank(comm, lambda: puncture_events.write(now, out / "events.csv"), rank0=True)
        if fields is not None and info.output:
            _on_every_rank(comm, lambda: fields.write(info.time, problem.u, stresses.cells))
        if out is not None and scene.output.animation and info.output:
            frames = out / "frames"
            frames.mkdir(exist_ok=True)
            _render(problem, stresses.cells, frames / f"frame_{info.step:06d}.png",
                    f"{scene.title}: travel {travel * 1e3:.0f} um", say, final_window=True)
        crack = f"  cracked to {row['crack_through_mm'] * 1e3:6.1f} um" if problem.fracture else ""
        line = (f"  step {info.step:4d}  t = {info.time:.5g} s  depth = {row['needle_depth_mm'] * 1e3:7.2f} um  "
                f"F = {row['reaction_force_N'] * 1e3:9.4f} mN{crack}  Newton {info.newton}  cutbacks {info.cutbacks}"
                f"{'  ' + hybrid.kind if hybrid and hybrid.kind != 'static' else ''}")
        if log is not None:
            say(line)
        else:
            progress.step(info, travel, row["reaction_force_N"], line)
        check_state(row, scene, bool(problem.visco), info, audit.largest_work, forces.deepest_at)
        checkpoint(info)
        if impact is not None:
            if travel >= motion.final_depth_mm:
                return f"the needle reached motion.final_depth_mm = {motion.final_depth_mm} mm"
            if impact.v < 0.0 and row["needle_depth_mm"] < 0.0 and row["reaction_force_N"] == 0.0:
                return "the needle rebounded clear of the skin"
        return ""

    failure = None
    try:
        onset = (None if scene.solver.locate_erosion == "off" or problem.erosion is None
                 else ErosionOnset(problem.erosion, every=scene.solver.locate_erosion == "every"))
        stepper.run(time_control(scene), on_step, constraint=problem.multiplier, event=onset, **start)
        progress.close()
    except SteppingError as err:
        failure = err
    except OutputError as err:  # the disk: stop, keep what was written, say so
        history.close()
        t_last = history.rows[-1]["time_s"] if history.rows else 0.0
        raise RunError(f"run stopped at t = {t_last:.6g} s: {err}; the history and fields written "
                       f"before are readable", RunResult(history.rows, dofs, len(history.rows), totals["newton"],
                                                          totals["krylov"], totals["cutbacks"],
                                                          effort.wall(), out,
                                                          failed_newton=totals["failed_newton"])) from None
    finally:
        progress.close()
        history.close()
        if fields is not None:
            try:
                fields.close()
            except RuntimeError:
                pass
        stepper.close()  # the run's stepper owns every solver (the hybrid's and the impact's their skin's too)
    rows = history.rows
    stopped = "" if failure is None else (f"run stopped at t = {failure.t:.6g} s (depth "
                                          f"{(problem.travel - scene.needle.initial_gap_mm) * 1e3:.2f} um): {failure}")
    found = puncture_events.detect(rows, scene.skin.layers[0].thickness_mm, edge, names[0], layer_bottoms)
    if problem.fracture and found:  # events.csv and the summary are for runs that can puncture
        if out is not None and comm.rank == 0:
            puncture_events.write(found, out / "events.csv")
        say("skinfem: events\n" + puncture_events.summary(found, names[0]))
    if out is not None and rows and comm.rank == 0 and scene.output.plots:
        force_depth_plot(rows, out / "force_depth.png", scene.title)
        energy_plot(rows, out / "energy.png", scene.title)
    if out is not None and rows and scene.output.render and stresses.cells is not None:
        _render(problem, stresses.cells, out / "deformed.png", scene.title, say)
    if out is not None and scene.output.animation and comm.rank == 0 and (out / "frames").is_dir():
        _animate(out / "frames", out / "insertion.gif", say)
    result = RunResult(rows, dofs, len(rows), totals["newton"], totals["krylov"], totals["cutbacks"],
                       effort.wall(), out, found, regime, stepper.stop_reason, totals["failed_newton"])
    if rows:
        viscous = " (with a Prony series the residual also holds the viscous work: elastic energy is the " \
                  "instantaneous Ogden energy)" if problem.visco else ""
        say("skinfem: " + energy_balance(rows) + viscous)
        if (note := residual_warning(rows, bool(problem.visco))):
            say("skinfem: warning: " + note)
        summary = summaries.summarise(scene, rows, found, result.wall, dofs, totals["newton"], energy_balance(rows),
                                      stepper.stop_reason, stopped)
        if out is not None:
            _on_every_rank(comm, lambda: (out / "summary.md").write_text(summaries.markdown(summary)), rank0=True)
        say(summaries.log_block(summary))
    if failure is not None:
        where = f"; history up to t = {failure.t:.6g} s is in {out}" if out is not None else ""
        raise RunError(stopped + where, result) from failure
    ended = f" ({result.stop_reason})" if result.stop_reason else ""
    snaps = f", {hybrid.snaps} steps quasi-static Newton could not take" if hybrid else ""
    failed = totals["failed_newton"]
    kept_not = "attempts cut back" + (" or located" if scene.solver.locate_erosion != "off" else "")
    failed_text = (f"and {failed} in {kept_not}" if not np.isnan(failed) else
                   f"those of {kept_not} not counted before the checkpoint it resumed from")
    say(f"skinfem: done{ended}, {len(rows)} steps, {totals['newton']} Newton iterations ({failed_text}), "
        f"{totals['cutbacks']} cutbacks{snaps}, {result.wall:.1f} s")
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
#: The augmented Lagrangian's multiplier has run away past this multiple of the stiffest layer's bulk modulus: no
#: contact pressure the skin can bear (the volumetric law's pressure kappa ln J reaches it at J = e^-RUNAWAY).
RUNAWAY = 100.0


def check_state(row: dict, scene, viscous: bool, info, W: float, where=None) -> None:
    """Stop a run whose state is no longer a solution of the model, though Newton converged: the needle pierced
    the penalty surface (``where``: the deepest node's reference position, mm), or the energy balance shows energy
    created beyond half the largest work W (mJ) so far (raises SteppingError, naming which)."""
    R = scene.needle.tip_radius_mm
    msg = ""
    if row["max_penetration_mm"] > PIERCED * R:
        at = "" if where is None else f" at the node ({', '.join(f'{1e3 * c:.4g}' for c in where)}) um of the reference"
        remedy = ("refine the mesh there: the augmented-Lagrangian updates (contact.enforcement) did not close the "
                  "gap at this penalty" if scene.contact.enforcement == "augmented-lagrangian" else
                  "enforce the contact by contact.enforcement = 'augmented-lagrangian': refining raises the penalty "
                  "only as 1/h")
        msg = (f"the needle pierced the contact surface{at}: penetration {row['max_penetration_mm'] * 1e3:.3g} um > "
               f"{PIERCED:g} x tip radius (penalty {physics.penalty(scene):.3g} N/mm^3 too soft for the surface's "
               f"deformation here; raise contact.penalty_factor, or {remedy})")
    if not viscous and W > 0 and row["energy_residual_mJ"] < -CREATED * W:
        msg = (f"energy created: residual {row['energy_residual_mJ']:.3g} mJ against the largest work {W:.3g} mJ "
               f"(kinetic {row['kinetic_energy_mJ']:.3g} mJ)")
    if msg:
        raise SteppingError(msg, info.time, info.dt, msg)


def check_multiplier(problem: Problem, w, t_last: float, dt: float) -> None:
    """Stop a run whose augmented-Lagrangian multiplier has run away (RUNAWAY x the stiffest bulk modulus): a node
    the contact cannot push out gathers pressure pass after pass, and the state it gives is no contact solution
    (raises SteppingError before the state is reported, naming the node; ``t_last``: the last reported time, s)."""
    m = problem.multiplier
    if m is None:
        return
    bound = RUNAWAY * max(layer.bulk_modulus for layer in problem.layers)
    nodes, n = problem.nodes, problem.nodes.nown
    mine: tuple = (-np.inf, [], np.nan)
    if n:
        i = int(np.argmax(m.field.x.array[:n]))  # this rank's largest lambda, and that node's gap only
        gap = float(nodes.gaps(nodes.X[i:i + 1], np.array([i]), w)[0])
        mine = (float(m.field.x.array[i]), nodes.X[i].tolist(), gap)
    lam, X, gap = max(problem.model.mesh.comm.allgather(mine), key=lambda f: f[0])
    if lam > bound:
        at = ", ".join(f"{round(1e3 * c, 1) + 0.0:.1f}" for c in X)
        msg = (f"the contact multiplier ran away: {lam:.3g} MPa at the node ({at}) um of the reference, "
               f"{1e3 * gap:.3g} um from the needle, beyond {RUNAWAY:g} x the stiffest layer's bulk modulus "
               f"({bound:.3g} MPa): the contact cannot hold that node (a crushed or folded cell beside the tip: see "
               f"folded_cells); this state is not reported. Enforce the contact by contact.enforcement = 'penalty' "
               f"here")
        raise SteppingError(msg, t_last, dt, msg)


def run_or_stop(scene, out=None, log=None, quiet: bool = False) -> tuple[RunResult, str]:
    """Run ``scene``; (result, status): status is "completed", or where and why the run stopped (its history up to
    there is in the result), for studies and benchmarks that report a stopped variant instead of failing."""
    try:
        return run(scene, out, log=log, quiet=quiet), "completed"
    except RunError as err:
        return err.result, stop_status(err)


def stop_status(err: RunError) -> str:
    """Where and why a run stopped, in a line: its message ("run stopped at t = ... (depth ...): why: details;
    more") up to the details."""
    return ": ".join(str(err).split(": ")[:2]).split("; ")[0]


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
    """deformed.png: the deformed skin as a full cross-section through the needle axis (:mod:`skinfem.render`),
    and in 3D deformed_3d.png, the view mirrored to the whole skin; every rank's cells, drawn by rank 0.
    ``final_window``: framed for the run's final travel (the frames of an animation keep one frame)."""
    from .mesh import FACETS
    from .render import gather_cells, gather_section, owned_cells, section

    msh = problem.model.mesh
    comm = msh.comm
    u1 = dolfinx.fem.Function(dolfinx.fem.functionspace(msh, ("Lagrange", 1, (msh.geometry.dim,))))
    u1.interpolate(problem.u)
    u1.x.scatter_forward()
    sc = problem.scene
    depth = -float(problem.tip.value)
    if final_window:
        depth = sc.motion.max_travel - sc.needle.initial_gap_mm
    size = min(sc.skin.radius_mm, max(4.0 * problem.shape.contact_radius_at(max(depth, 0.0)), 2.0 * depth) + 0.05)
    window = (size, min(sc.skin.depth_mm, 1.5 * size))
    pts = problem.shape.outline()
    if sc.needle.backing_radius_mm is not None:  # the patch's backing: its face through the needle's base
        pts = np.vstack([pts, [[min(sc.needle.backing_radius_mm, size), sc.needle.length_mm]]])
    outline = np.c_[pts[:, 0], pts[:, 1] + float(problem.tip.value)]
    outline = outline[(outline[:, 0] <= size) & (outline[:, 1] <= 0.3 * size)]
    plane = None
    if msh.geometry.dim == 3:  # the plane y = 0: a symmetry plane, or the half model's crack plane
        tags = problem.model.facet_tags
        plane = np.concatenate([tags.find(FACETS["sym_y"]), tags.find(FACETS["crack_y"])])
    alive = problem.erosion.cell_alive() if problem.erosion is not None else None
    cut = gather_section(comm, section(u1, vm_cells, problem.layer_of_cell, alive, plane))
    view = gather_cells(comm, owned_cells(u1, vm_cells)) if msh.geometry.dim == 3 and not final_window else None
    if comm.rank != 0:
        return
    from .render import cross_section_png, deformed_png

    assert cut is not None, "gathered on rank 0"
    try:
        cross_section_png(cut, path, title, window, outline)
    except Exception as err:  # a picture must not cost the run; say why it is missing
        say(f"skinfem: {path.name} not written: {err}")
    if view is not None:
        mirrors = {"quarter": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), "half": ((0.0, 1.0, 0.0),)}[sc.skin.model]
        try:
            deformed_png(view, path.with_name(path.stem + "_3d.png"), title, mirrors=mirrors)
        except Exception as err:
            say(f"skinfem: {path.stem}_3d.png not written: {err}")
