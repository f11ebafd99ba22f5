"""The Python API for notebooks: skinfem.load with overrides as values, skinfem.simulate twice in one session
(the module of the run no longer shadows the function), the history as columns, the plot."""

from __future__ import annotations

import numpy as np
import pytest

import skinfem

CHEAP = {"motion": {"final_depth_mm": 0.004}, "output": {"render": False, "plots": False, "xdmf": False}}


def test_load_takes_values_merged_into_the_file():
    s = skinfem.load("demos/paper.toml", needle={"tip_radius_mm": 0.01}, **{"skin.layers.1.mu_MPa": [0.03]})
    file_only = skinfem.load("demos/paper.toml")
    assert s.needle.tip_radius_mm == 0.01 and s.skin.layers[1].mu_MPa == [0.03]
    assert s.needle.base_radius_mm == file_only.needle.base_radius_mm  # the section merged, not replaced
    with pytest.raises(skinfem.SceneError, match="needle.tip_radius_mm = True"):
        skinfem.load(None, needle={"tip_radius_mm": True})
    with pytest.raises(skinfem.SceneError, match="skin.layers has 2 entries"):
        skinfem.load(None, **{"skin.layers.4.mu_MPa": [1.0]})


def test_simulate_twice_and_read_the_history(tmp_path):
    scene = skinfem.load(None, **CHEAP)
    a = skinfem.simulate(scene, log=lambda m: None)
    b = skinfem.simulate(scene, tmp_path / "b", log=lambda m: None)  # the second call: no name clash
    c = skinfem.run(scene, log=lambda m: None)
    h = a.history
    assert isinstance(h["reaction_force_N"], np.ndarray) and h["reaction_force_N"].dtype == float
    assert len(h["time_s"]) == a.steps > 1
    np.testing.assert_array_equal(h["reaction_force_N"], b.history["reaction_force_N"])
    np.testing.assert_array_equal(h["reaction_force_N"], c.history["reaction_force_N"])
    assert h["reaction_force_N"][-1] > 0.0 and h["tip_layer"][-1] == "epidermis"
    ax = a.plot()
    assert "mN" in ax.get_ylabel() and "um" in ax.get_xlabel()
    x, y = ax.lines[0].get_data()
    np.testing.assert_allclose(y, 1e3 * h["reaction_force_N"])
    with pytest.raises(KeyError, match="not a history column"):
        a.plot("force")


@pytest.mark.parametrize("analysis", ["quasi-static", "hybrid"])
def test_a_finished_run_frees_its_solvers(analysis, monkeypatch):
    """Every nonlinear solver a run made (each with its Jacobian and, with MUMPS, its factors) is destroyed when the
    run ends, not when Python's garbage collector gets to it: a notebook that runs scene after scene holds no old
    run's factors, and under MPI every rank frees them at the same point."""
    from skinfem import solver

    made = []
    init = solver.NonlinearSolver.__init__

    def recording(self, *args, **kwargs):
        init(self, *args, **kwargs)
        made.append(self)

    monkeypatch.setattr(solver.NonlinearSolver, "__init__", recording)
    skinfem.simulate(skinfem.load(None, solver={"analysis": analysis}, **CHEAP), log=lambda m: None)
    assert len(made) >= (2 if analysis == "hybrid" else 1)
    assert all(s.snes.handle == 0 and s.A.handle == 0 for s in made)
