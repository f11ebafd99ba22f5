"""Adaptive time stepping shared by the quasi-static and dynamic steppers.

A step that fails (SNES diverges, or a non-finite state) is restored and retried with half the time step, and the
run goes on with the step that worked; after an easy step (few Newton iterations, not counting those that re-balance
the body at the step's load after an erosion) the step grows by ``grow``, but after a cut-back only once ``calm`` easy
steps in a row have passed (through a snap, growing at once fails every other step, each failure a whole Newton
budget). With ``recall``, a step's second cut-back goes at once to the step that crossed the last snap (when that
is smaller), so that each snap after the first is not found again by halving from a travel-sized step (an eroding
core's every row: about 15 failed solves). With a ``constraint`` (the augmented Lagrangian's contact multiplier), a
solved step is solved again at its load as long as the constraint, shown the step's balanced displacement, changes
(its re-solves count as re-balancing, not as the step's hardness), and a failed step restores it too. With an
``event`` (the consumed core's onset of erosion), a solved step that takes the event's measure past 1 is taken
again shorter, to where the measure, linear over the step, reaches it, so that the event lands at a step's end (the
attempts taken again count as attempts not kept, not as cut-backs). Output times are hit exactly. Below ``dt_min``
the run stops with :class:`SteppingError`; everything accepted before stays written. ``on_step(info)`` may return a
reason (str) to end the run early (e.g. the needle left the skin).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Protocol

from .solver import LinearSolverResourceError, SolverError


class SteppingError(RuntimeError):
    """The stepper could not advance: ``t`` is the last converged time, ``dt`` the step that failed last."""

    def __init__(self, message: str, t: float, dt: float, cause: str):
        super().__init__(message)
        self.t, self.dt, self.cause = t, dt, cause


@dataclass
class StepInfo:
    step: int
    time: float
    dt: float
    newton: int
    krylov: int
    cutbacks: int
    wall: float
    output: bool
    dt_next: float = 0.0  # the step the next one will try (s): with ``step`` and ``time``, where a resumed run starts
    hold_next: int = 0  # easy steps still needed before the step may grow (after a cut-back)
    recall_next: float = 0.0  # the step that crossed the last snap (s; 0: none yet), with ``recall``
    failed_newton: int = 0  # Newton iterations of the attempts not kept (cut back or located; ``newton``: the kept)
    passes: int = 0  # the constraint's passes in the attempt kept (each one solve more, its iterations in ``newton``)
    located: int = 0  # attempts taken again shorter to land on an event (their iterations in ``failed_newton``)


@dataclass
class TimeControl:
    end: float
    dt_initial: float
    dt_min: float
    dt_max: float
    max_cutbacks: int = 12
    easy_iterations: int = 5
    grow: float = 1.5
    cut: float = 0.5
    calm: int = 3
    recall: bool = False
    accelerate: bool = False  # the k-th failed attempt of a step cuts it by cut^k, not cut
    output_times: list[float] = field(default_factory=list)


class Constraint(Protocol):
    """A constraint enforced by passes within a step (:class:`skinfem.contact.ContactMultiplier`)."""

    def save(self) -> None: ...

    def restore(self) -> None: ...

    def augment(self, w) -> bool:
        """Whether the trial state's balanced displacement w violates the constraint, which then tightens itself
        (the step must be solved again); False also once the step has had its passes."""
        ...


class Event(Protocol):
    """A level that a measure of the state crosses, which steps land on rather than step past
    (:class:`skinfem.erosion.ErosionOnset`)."""

    def armed(self) -> bool:
        """Whether the step that starts from the accepted state should land on the event."""
        ...

    def measure(self) -> float:
        """The measure at the present state (-): the event where it reaches 1; about linear over a step."""
        ...


#: A step lands on an event when it ends with the event's measure in [1, 1 + EVENT_BAND] (-).
EVENT_BAND = 0.01
#: Attempts of one step taken again shorter to land on an event; the last one is kept whatever it gives.
LOCATE_TRIES = 3


class Stepper(ABC):
    """A time stepper: ``save``/``restore`` the state around a trial step, ``predict(t, dt)``,
    ``solve(t, dt) -> SolveStats``, ``accept(t, dt)``; ``state()``/``load_state(state)`` the whole state between
    steps (nested dicts of numpy arrays and numbers, this rank's part), which a checkpoint writes and a resumed run
    reads back. ``stop_reason``: why :meth:`run` ended before its end time ("" if it did not)."""

    stop_reason: str = ""

    @abstractmethod
    def save(self) -> None: ...

    @abstractmethod
    def restore(self) -> None: ...

    @abstractmethod
    def predict(self, t: float, dt: float) -> None: ...

    @abstractmethod
    def solve(self, t: float, dt: float): ...

    @abstractmethod
    def accept(self, t: float, dt: float) -> None: ...

    @abstractmethod
    def trial_balanced(self):
        """The displacement Function where the solved trial step's forces balance (its end, or an alpha-level)."""

    @abstractmethod
    def state(self) -> dict: ...

    @abstractmethod
    def load_state(self, state: dict) -> None: ...

    def close(self) -> None:
        """Free the stepper's PETSc objects (solvers, matrices): the run is over."""

    def run(self, control: TimeControl, on_step=None, t0: float = 0.0, dt0: float | None = None,
            n0: int = 0, hold0: int = 0, recall0: float = 0.0,
            constraint: Constraint | None = None, event: Event | None = None) -> list[StepInfo]:
        """Step from t0 (s) to ``control.end``; a resumed run passes the step to try first (``dt0``), the number
        of steps already taken (``n0``), the easy steps still needed before growth (``hold0``) and the step that
        crossed the last snap (``recall0``)."""
        t, n, hold, recalled = t0, n0, hold0, recall0
        dt = min(control.dt_initial, control.dt_max) if dt0 is None else dt0
        self.stop_reason = ""
        outputs = sorted(x for x in control.output_times if t0 < x <= control.end + 1e-14 * control.end)
        infos: list[StepInfo] = []
        start = time.perf_counter()
        eps = 1e-12 * control.end
        while t < control.end - eps:
            next_out = next((x for x in outputs if x > t + eps), control.end)
            step = min(dt, next_out - t)
            if next_out - (t + step) < 0.25 * step:  # do not leave a sliver before an output time
                step = next_out - t
            cutbacks, failed, located, planned = 0, 0, 0, step
            self.save()
            if constraint is not None:
                constraint.save()
            start_measure = event.measure() if event is not None and event.armed() else 1.0
            while True:
                try:
                    self.predict(t, step)
                    stats, passes = self.solve(t, step), 0
                    while constraint is not None and constraint.augment(self.trial_balanced()):
                        passes += 1
                        more = self.solve(t, step)
                        stats.newton += more.newton
                        stats.settle_newton += more.newton
                        stats.krylov += more.krylov
                except LinearSolverResourceError as err:
                    self.restore()
                    if constraint is not None:
                        constraint.restore()
                    raise SteppingError(f"step from t = {t:.6g} s failed (dt = {step:.3g} s), and a shorter step "
                                        f"would fail alike, so it was not cut back: {err}", t, step, str(err)) from err
                except (SolverError, FloatingPointError) as err:
                    self.restore()
                    if constraint is not None:
                        constraint.restore()
                    cutbacks += 1
                    failed += SolverError.iterations_of(err)
                    tried, step = step, step * control.cut ** (cutbacks if control.accelerate else 1)
                    if control.recall and cutbacks == 2 and recalled > 0.0:
                        step = min(step, recalled)
                    if step < control.dt_min or cutbacks > control.max_cutbacks:
                        raise SteppingError(
                            f"step from t = {t:.6g} s failed after {cutbacks} cutbacks "
                            f"(last dt = {tried:.3g}"
                            f" s, dt_min = {control.dt_min:.3g} s): {err}", t, tried, str(err)) from err
                    continue
                if event is None or start_measure >= 1.0 or located == LOCATE_TRIES:
                    break
                end_measure = event.measure()
                if end_measure <= 1.0 + EVENT_BAND:
                    break  # short of the event or on it
                # past it: again, to where the measure (linear over the step) reaches the band's middle
                fraction = (1.0 + 0.5 * EVENT_BAND - start_measure) / (end_measure - start_measure)
                fraction = min(max(fraction, 0.05), 0.95)
                if step * fraction < control.dt_min:
                    break
                self.restore()  # the step went past the event: again, ending where the event is estimated to fall
                if constraint is not None:
                    constraint.restore()
                located += 1
                failed += stats.newton
                step *= fraction
            if cutbacks:
                recalled = step
            t_new = t + step
            if abs(t_new - next_out) <= eps:
                t_new = next_out
            self.accept(t_new, step)
            n += 1
            is_out = not outputs or any(abs(t_new - x) <= eps for x in outputs) or t_new >= control.end - eps
            easy = stats.newton - stats.settle_newton <= control.easy_iterations and cutbacks == 0
            if cutbacks:
                hold = control.calm
            elif easy and hold > 0:
                hold -= 1
            worked = planned if located and not cutbacks else step  # a step shortened to an event was not too long
            if easy and hold == 0:
                dt = min(worked * control.grow, control.dt_max)
            else:  # a hard or cut-back step, or too soon after one: go on with the step that worked
                dt = min(worked, control.dt_max)
            info = StepInfo(n, t_new, step, stats.newton, stats.krylov, cutbacks, time.perf_counter() - start, is_out,
                            dt, hold, recalled, failed, passes, located)
            infos.append(info)
            t = t_new
            if on_step is not None and (reason := on_step(info)):
                self.stop_reason = reason
                break
        return infos
