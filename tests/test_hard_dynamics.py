"""Hard dynamic cases must converge (by cutting the step back) or stop with a clear message, never give NaN:
a 10 m/s impact (faster than the dermis' shear waves) on the default mesh, and a 5 um tip at 1 mm/s."""

from __future__ import annotations

import math

import pytest

from skinfem.scene import load_scene
from skinfem.simulation import RunError, run, stop_status

QUIET = ["output.render=false", "output.xdmf=false", "output.plots=false"]


def run_or_stop(overrides):
    """(rows, message): a completed run has message ''; a stopped one names the time and the depth it reached."""
    try:
        result = run(load_scene(None, QUIET + overrides), None, log=lambda m: None)
        return result, ""
    except RunError as err:
        msg = str(err)
        assert msg.startswith("run stopped at t = ") and "depth" in msg, msg
        assert msg.startswith(stop_status(err)) and stop_status(err).count(": ") == 1  # a study's status: where, why
        return err.result, msg


def finite(rows) -> bool:
    """Every number of every row finite (NaN by definition: the crack's lead where there is no crack plane, the
    core front's loading where there is no consumed core)."""
    undefined = ("crack_lead_mm", "core_front_loading")
    return all(math.isfinite(v) for r in rows for k, v in r.items() if isinstance(v, float) and k not in undefined)


def test_impact_10_m_per_s_default_mesh():
    v = 1e4  # mm/s
    result, msg = run_or_stop(['motion.drive="impact"', f"motion.impact_velocity_mm_per_s={v}",
                               "motion.final_depth_mm=0.04", f"motion.final_time_s={1e-4}",
                               f"solver.dt_max_s={2e-3 / v}", f"solver.dt_initial_s={1e-3 / v}"])
    rows = result.rows
    assert rows and finite(rows)
    assert result.regime.analysis == "dynamic" and result.regime.mach > 1.0
    if not msg:
        assert result.stop_reason.startswith("the needle reached motion.final_depth_mm")
    # a 1 mg needle at 10 m/s carries 0.05 mJ: it is barely slowed over 40 um of skin
    assert rows[-1]["needle_velocity_mm_per_s"] > 0.9 * v
    assert rows[-1]["reaction_force_N"] > 0.0


def test_5um_tip_at_1_mm_per_s():
    result, msg = run_or_stop(["needle.tip_radius_mm=0.005", "motion.velocity_mm_per_s=1.0",
                               "motion.final_depth_mm=0.03"])
    assert result.rows and finite(result.rows)
    assert result.rows[-1]["reaction_force_N"] > 0.0
    if not msg:
        assert result.rows[-1]["needle_depth_mm"] == pytest.approx(0.03, rel=1e-9)


def test_a_pierced_contact_stops_the_run_with_its_reason():
    """A penalty far too soft (10 N/mm^3) lets the needle sink into the surface: the run must stop once the
    penetration exceeds a quarter of the tip radius, naming it, with the history up to there kept."""
    result, msg = run_or_stop(["contact.penalty_N_per_mm3=10", "motion.final_depth_mm=0.03",
                               "mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1"])
    assert "the needle pierced the contact surface" in msg and "penetration" in msg
    why = stop_status(RunError(msg, result)).split(": ")[1]  # what a study's table says of the stopped variant
    assert why.startswith("the needle pierced the contact surface at the node (") and "penetration" not in why
    assert result.rows and result.rows[-1]["max_penetration_mm"] > 0.25 * 0.02
    assert all(r["max_penetration_mm"] <= 0.25 * 0.02 for r in result.rows[:-1])


@pytest.mark.parametrize("enforcement", ["penalty", "augmented-lagrangian"])
def test_the_pierced_contact_names_the_remedy_the_scene_has_not_taken(enforcement):
    """The stop's remedy is one the scene has not taken: augmented Lagrangian for a penalty, a finer mesh where
    the augmented-Lagrangian updates did not close the gap."""
    from types import SimpleNamespace

    from skinfem.scene import load_scene
    from skinfem.simulation import check_state
    from skinfem.stepping import SteppingError

    scene = load_scene(None, [f'contact.enforcement="{enforcement}"'])
    row = dict(max_penetration_mm=0.3 * scene.needle.tip_radius_mm, energy_residual_mJ=0.0, kinetic_energy_mJ=0.0)
    with pytest.raises(SteppingError) as err:
        check_state(row, scene, False, SimpleNamespace(time=0.1, dt=0.01), 1.0, where=(0.0, -0.15))
    msg = str(err.value)
    assert "pierced the contact surface at the node (0, -150) um" in msg
    assert ("enforce the contact by contact.enforcement = 'augmented-lagrangian'" in msg) == (enforcement == "penalty")
    assert ("refine the mesh there" in msg) == (enforcement != "penalty")
