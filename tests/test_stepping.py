"""Adaptive stepping: failed steps are restored, cut back and retried; easy steps grow; output times are hit
exactly; below dt_min the run stops with a clear message and the history written so far stays readable."""

from __future__ import annotations

import csv
import math

import pytest

from skinfem.scene import load_scene
from skinfem.simulation import RunError, run, time_control
from skinfem.solver import SolverError, SolveStats
from skinfem.stepping import EVENT_BAND, LOCATE_TRIES, Stepper, SteppingError, TimeControl


class Toy(Stepper):
    """A 'solver' that diverges whenever the step is larger than max_dt (at times after fail_after)."""

    def __init__(self, max_dt: float, fail_after: float = 0.0):
        self.max_dt, self.fail_after = max_dt, fail_after
        self.value, self.saved, self.trials = 0.0, 0.0, []

    def trial_balanced(self):
        return None

    def state(self) -> dict:
        return {"value": self.value}

    def load_state(self, state: dict) -> None:
        self.value = state["value"]

    def save(self):
        self.saved = self.value

    def restore(self):
        self.value = self.saved

    def predict(self, t, dt):
        self.value = float("nan")  # a failed attempt leaves garbage behind

    def solve(self, t, dt):
        self.trials.append(dt)
        if t >= self.fail_after and dt > self.max_dt:
            raise SolverError("DIVERGED_LINE_SEARCH", 3, 1.0)
        self.value = t + dt
        return SolveStats(2, 2, 0.0, "CONVERGED_FNORM_ABS")

    def accept(self, t, dt):
        assert self.value == pytest.approx(t)


def test_cutback_retry_grow_and_output_times():
    toy = Toy(max_dt=0.03)
    infos = toy.run(TimeControl(end=1.0, dt_initial=0.1, dt_min=1e-4, dt_max=0.2, output_times=[0.5, 1.0]))
    assert infos[-1].time == 1.0 and any(i.time == 0.5 for i in infos)
    assert infos[0].cutbacks == 2 and infos[0].dt == pytest.approx(0.025)  # 0.1 -> 0.05 -> 0.025
    assert all(i.dt <= 0.03 + 1e-15 for i in infos)
    assert max(toy.trials) > 0.03  # it keeps trying to grow after easy steps
    assert sum(i.output for i in infos) == 2


def test_the_iterations_of_attempts_cut_back_are_counted_apart():
    """Each failed attempt's Newton iterations (the toy's solver reports 3) go to the step's ``failed_newton``; the
    iterations of the attempt kept stay ``newton``."""
    toy = Toy(max_dt=0.03)
    infos = toy.run(TimeControl(end=1.0, dt_initial=0.1, dt_min=1e-4, dt_max=0.2))
    assert sum(i.cutbacks for i in infos) >= 2
    assert all(i.failed_newton == 3 * i.cutbacks and i.newton == 2 for i in infos)


@pytest.mark.parametrize("grow", [1.5, 2.0, 3.0])
def test_easy_steps_grow_by_the_scenes_factor(grow):
    """From a small first step, each easy step multiplies the next by ``grow`` until dt_max."""
    toy = Toy(max_dt=1.0)
    infos = toy.run(TimeControl(end=1.0, dt_initial=1e-4, dt_min=1e-6, dt_max=0.05, grow=grow))
    ratios = [b.dt / a.dt for a, b in zip(infos, infos[1:]) if b.dt < 0.05 and b.time < 1.0 - 0.05]
    assert ratios and all(r == pytest.approx(grow) for r in ratios)
    scene = load_scene(None, [f"solver.step_growth={grow}"])
    assert time_control(scene).grow == grow


def test_after_a_cutback_the_step_waits_for_calm_steps_before_growing():
    """Through a long hard stretch (steps above max_dt fail), growing at once after each cut-back fails every other
    step; waiting for 3 easy steps fails about half as often (one failure per four steps, not per two)."""
    failures = {}
    for calm in (0, 3):
        toy = Toy(max_dt=0.03)
        infos = toy.run(TimeControl(end=1.0, dt_initial=0.02, dt_min=1e-4, dt_max=0.2, calm=calm))
        assert infos[-1].time == pytest.approx(1.0)
        failures[calm] = len(toy.trials) - len(infos)
        held = [i for i in infos if i.cutbacks]
        assert all(i.hold_next == calm for i in held)
    assert failures[3] < 0.65 * failures[0]


class Snaps(Toy):
    """Steps that start within one of the snaps [x, x + width] (x in ``at``: as the erosion of a row of cells
    applied at the start of the step after it went) fail unless at most ``max_dt`` long."""

    def __init__(self, at, max_dt, width=0.05):
        super().__init__(max_dt)
        self.at, self.width = at, width

    def solve(self, t, dt):
        self.trials.append(dt)
        if dt > self.max_dt and any(x <= t < x + self.width for x in self.at):
            raise SolverError("DIVERGED_LINE_SEARCH", 3, 1.0)
        self.value = t + dt
        return SolveStats(2, 2, 0.0, "CONVERGED_FNORM_ABS")


def test_recall_enters_each_later_snap_with_two_failures():
    """Three alike snaps, each entered from travel-sized steps of 0.05 and crossed only by steps of at most 1e-3:
    halving finds that size again at each (6 failures); with ``recall`` the second failure goes to the step that
    crossed the last snap (2 failures at the later snaps), and the step info carries it for a resumed run."""
    entries = {}
    for recall in (False, True):
        toy = Snaps([0.2, 0.5, 0.8], 1e-3)
        infos = toy.run(TimeControl(end=1.0, dt_initial=0.05, dt_min=1e-6, dt_max=0.05, recall=recall))
        assert infos[-1].time == pytest.approx(1.0)
        entries[recall] = [i.cutbacks for i in infos if i.cutbacks > 1]
    assert entries[False] == [6, 6, 6]
    assert entries[True] == [6, 2, 2]
    assert 0.0 < infos[-1].recall_next <= 1e-3


@pytest.mark.parametrize("need", [2.0**-k for k in (1, 3, 4, 6, 10, 15)])
def test_accelerating_cutbacks_reach_a_snap_in_fewer_attempts(need):
    """A snap crossed only by a step of at most ``need`` of the one that met it: halving takes n = log2(1/need)
    failures and lands on it; ``accelerate`` (the k-th failure cuts by 2^k) takes the least m with m(m+1)/2 >= n
    and lands at most 2^(m-1) below it (above half of ``need`` when it is a triangular power: 2^-1, 2^-3, 2^-6,
    2^-10, 2^-15)."""
    n = round(-math.log2(need))
    m = next(m for m in range(1, 20) if m * (m + 1) // 2 >= n)
    for accelerate, failures in ((False, n), (True, m)):
        toy = Snaps([0.2], need * 0.05)
        infos = toy.run(TimeControl(end=0.3, dt_initial=0.05, dt_min=1e-9, dt_max=0.05, max_cutbacks=40,
                                    accelerate=accelerate))
        crossing = next(i for i in infos if i.cutbacks)
        assert crossing.cutbacks == failures
        assert crossing.dt == pytest.approx(0.05 * 2.0 ** -(m * (m + 1) // 2 if accelerate else n))
        assert crossing.dt <= need * 0.05 + 1e-15 and infos[-1].time == pytest.approx(0.3)


class Crossing:
    """An event at time ``at``: its measure (value / at)^power over the toy's state, armed until it is passed."""

    def __init__(self, toy: Toy, at: float, power: float = 1.0):
        self.toy, self.at, self.power = toy, at, power

    def armed(self) -> bool:
        return self.toy.value < self.at

    def measure(self) -> float:
        return (self.toy.value / self.at) ** self.power


@pytest.mark.parametrize("power", [1.0, 2.0, 0.5])
def test_a_step_lands_on_an_event_instead_of_stepping_past_it(power):
    """Steps of 0.1 pass an event at t = 0.537 between 0.5 and 0.6. With the event, the step from 0.5 that ends past
    it is taken again shorter, to the end of the measure's band (1 to 1 + EVENT_BAND: exactly, the measure being
    linear; curved either way, within the tries allowed, a step landing short of it first); the attempts taken again
    count as not kept (2 iterations each), not as cut-backs, and the next step is the one planned (0.1: it was not
    too long)."""
    at, band = 0.537, 1.0 + EVENT_BAND
    for located in (False, True):
        toy = Toy(max_dt=1.0)
        event = Crossing(toy, at, power) if located else None
        infos = toy.run(TimeControl(end=1.0, dt_initial=0.1, dt_min=1e-6, dt_max=0.1), event=event)
        assert infos[-1].time == pytest.approx(1.0) and all(i.cutbacks == 0 for i in infos)
        on = [i for i in infos if 1.0 <= (i.time / at) ** power <= band]
        if not located:
            assert not on and all(i.located == 0 for i in infos)
            continue
        assert len(on) == 1 and 1 <= on[0].located <= LOCATE_TRIES
        if power == 1.0:
            assert on[0].located == 1 and on[0].time == pytest.approx(at * (1.0 + 0.5 * EVENT_BAND))
        assert on[0].failed_newton == 2 * on[0].located and on[0].dt_next == pytest.approx(0.1)
        assert all(i.located == 0 for i in infos if i.time > on[0].time)  # passed: disarmed


def test_gives_up_below_dt_min_with_the_last_good_time():
    toy = Toy(max_dt=1e-6, fail_after=0.3)
    with pytest.raises(SteppingError) as err:
        toy.run(TimeControl(end=1.0, dt_initial=0.1, dt_min=1e-3, dt_max=0.1))
    assert err.value.t == pytest.approx(0.3) and toy.value == pytest.approx(0.3)
    assert "DIVERGED_LINE_SEARCH" in str(err.value) and "dt_min" in str(err.value)


def test_failed_run_keeps_readable_history(tmp_path):
    """A run whose Newton budget is too small stops with RunError naming where and why; history.csv is intact, and
    summary.md says at its top that the run stopped, where and why, in the error's words."""
    scene = load_scene(None, ["motion.final_depth_mm=0.03", "solver.max_iterations=3", "solver.max_cutbacks=0",
                              "output.render=false", "output.plots=false"])
    with pytest.raises(RunError) as err:
        run(scene, tmp_path, log=lambda m: None)
    msg = str(err.value)
    assert "run stopped at t =" in msg and "DIVERGED_MAX_IT" in msg and str(tmp_path) in msg
    with open(tmp_path / "history.csv") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        assert float(row["reaction_force_N"]) >= 0.0
    assert (tmp_path / "scene.toml").exists()
    summary = (tmp_path / "summary.md").read_text()
    stopped = msg.split("; history up to")[0]
    assert f"**Stopped before its end time**: {stopped}." in summary
    assert summary.index("Stopped before") < summary.index("Largest needle force")
