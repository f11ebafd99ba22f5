"""Scene validation: every bad input is one clear error naming the field, its value and the allowed range,
raised before any mesh is built; the CLI prints it without a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skinfem.scene import Scene, SceneError, load_scene, scene_from_dict

DEMOS = Path(__file__).resolve().parent.parent / "demos"


def test_defaults_are_the_paper_scene():
    s = load_scene()
    assert s.skin.radius_mm == 0.3 and s.skin.depth_mm == pytest.approx(0.8)
    epi, derm = s.skin.layers
    assert (epi.mu_MPa, epi.alpha, derm.mu_MPa, derm.alpha) == ([4.0991], [2.9814], [0.0226], [3.2876])
    assert epi.thickness_mm == 0.075
    assert epi.bulk_modulus == pytest.approx(20 * 4.0991) and epi.poisson_ratio == pytest.approx(58 / 122)
    n = s.needle
    assert (n.tip_radius_mm, n.base_radius_mm, n.length_mm, n.shape) == (0.02, 0.1, 0.6, "rounded-cone")
    assert (s.motion.velocity_mm_per_s, s.motion.ramp_time_s) == (0.36, 0.1)


def test_demo_scenes_validate_and_round_trip(tmp_path):
    for path in sorted(DEMOS.glob("*.toml")):
        s = load_scene(path)
        again = tmp_path / path.name
        again.write_text(s.to_toml())
        # scene.toml writes a library set's layers out in full: the same skin, without the set's name as a label
        assert load_scene(again) == s.model_copy(update={"skin": s.skin.model_copy(update={"layer_set": None})})


def test_motion_travel_is_continuous_and_invertible():
    m = load_scene().motion
    tr = m.ramp_time_s
    assert m.travel(tr * (1 - 1e-9)) == pytest.approx(m.travel(tr * (1 + 1e-9)), abs=1e-9)
    for d in (0.001, 0.018, 0.1, 0.5):
        assert m.travel(m.time_at_travel(d)) == pytest.approx(d, rel=1e-12)


BAD = [
    ({"needle": {"tip_radius_mm": 0.2}}, "needle", "0.2", "base_radius_mm"),
    ({"needle": {"tip_radius_mm": -0.01}}, "needle.tip_radius_mm", "-0.01", "greater than 0"),
    ({"needle": {"tip_raduis_mm": 0.01}}, "needle.tip_raduis_mm", "", "unknown key"),
    ({"needle": {"shape": "pyramid"}}, "needle.shape", "pyramid", "rounded-cone"),
    ({"skin": {"radius_mm": "wide"}}, "skin.radius_mm", "wide", "number"),
    ({"skin": {"model": "full"}}, "skin.model", "full", "axisymmetric"),
    ({"skin": {"layers": [{"name": "a", "thickness_mm": 0.0, "mu_MPa": [1.0], "alpha": [2.0]}]}},
     "skin.layers.0.thickness_mm", "0.0", "greater than 0"),
    ({"skin": {"layers": [{"name": "a", "thickness_mm": 0.5, "mu_MPa": [1.0, 2.0], "alpha": [2.0]}]}},
     "skin.layers.0", "", "must match"),
    ({"skin": {"layers": [{"name": "a", "thickness_mm": 0.5, "mu_MPa": [-1.0], "alpha": [-2.0]}]}},
     "skin.layers.0", "sum(mu_MPa) = -1", "initial shear modulus must be > 0"),
    ({"motion": {"final_depth_mm": 0.9}}, "scene", "0.9", "skin depth"),
    ({"needle": {"length_mm": 0.05}, "motion": {"final_depth_mm": 0.1}}, "scene", "0.1", "needle.length_mm"),
    ({"mesh": {"size_path_mm": 0.05}}, "scene", "0.05", "tip_radius_mm"),
    ({"mesh": {"size_path_mm": 1e-6}}, "scene", "1e-06", "finer than sensible"),
    ({"mesh": {"size_tip_mm": 0.006}}, "scene", "size_tip_mm = 0.006", "<= size_path_mm = 0.004"),
    ({"mesh": {"size_tip_mm": 1e-6}}, "scene", "1e-06", "finer than sensible"),
    ({"cohesive": {"radius_mm": 0.4}}, "scene", "radius_mm = 0.4", "<= skin.radius_mm = 0.3"),
    ({"mesh": {"degree": 4}}, "mesh.degree", "4", "less than or equal to 3"),
    ({"solver": {"rho_infinity": 1.5}}, "solver.rho_infinity", "1.5", "less than or equal to 1"),
    ({"motion": {"final_depth_mm": None, "final_time_s": None}}, "motion", "", "final_time_s or final_depth_mm"),
    ({"tittle": "x"}, "tittle", "", "unknown key"),
    ({"cohesive": {"enabled": True, "layers": {"dermis": {"normal_strength_MPa": 0.01}}}}, "scene",
     "dermis.normal_strength_MPa", "shear toughness only"),
    ({"skin": {"model": "plane-strain"}, "cohesive": {"enabled": True, "layers": {"dermis": {
        "shear_toughness_J_per_m2": 1.0}}}}, "scene", "shear_toughness_J_per_m2", "pure mode I"),
    ({"skin": {"model": "half"}, "cohesive": {"enabled": True, "planes": 2}}, "scene", "planes = 2", "quarter"),
    ({"skin": {"model": "plane-strain"}, "cohesive": {"enabled": True, "core_criterion": "griffith"}}, "scene",
     "core_criterion = 'griffith'", "axisymmetric"),
    ({"cohesive": {"enabled": True, "core_criterion": "griffith"}, "solver": {"analysis": "dynamic"}}, "scene",
     "core_criterion = 'griffith'", "'hybrid'"),
    ({"cohesive": {"enabled": True, "core_criterion": "griffith"}, "solver": {"snap": "inertia"}}, "scene",
     "core_criterion = 'griffith'", "'dynamic-relaxation'"),
    ({"cohesive": {"core_criterion": "energy"}}, "cohesive.core_criterion", "energy",
     "'local', 'nonlocal' or 'griffith'"),
    ({"cohesive": {"planes": 3}}, "cohesive.planes", "3", "less than or equal to 2"),
    ({"skin": {"model": "half"}, "cohesive": {"enabled": True, "stiffness_N_per_mm3": 2.9}}, "scene", "0.2529",
     "raise K"),
    ({"cohesive": {"normal_toughness_J_per_m2": -1}}, "cohesive.normal_toughness_J_per_m2", "-1", "greater than 0"),
    ({"skin": {"layers": [{"name": "a", "thickness_mm": 0.5, "mu_MPa": [1.0], "alpha": [2.0],
                           "prony": [{"g": 0.6, "tau_s": 1.0}, {"g": 0.5, "tau_s": 0.1}]}]}},
     "skin.layers.0", "sum of g = 1.1", "must be < 1"),
    ({"skin": {"layers": [{"name": "a", "thickness_mm": 0.5, "mu_MPa": [1.0], "alpha": [2.0],
                           "prony": [{"g": 0.3, "tau_s": 0.0}]}]}}, "skin.layers.0.prony.0.tau_s", "0.0",
     "greater than 0"),
    ({"motion": {"drive": "impact"}}, "motion", "", "needs final_time_s"),
    ({"motion": {"drive": "impact", "final_time_s": 1e-4}, "solver": {"analysis": "quasi-static"}}, "scene",
     "quasi-static", "dynamic"),
    ({"motion": {"drive": "impact", "final_time_s": 1e-4, "impact_velocity_mm_per_s": 0.0}}, "motion",
     "impact_velocity_mm_per_s = 0", "nothing moves"),
    ({"skin": {"model": "plane-strain"}, "cohesive": {"enabled": True, "layers": {"derm": {}}}}, "scene", "'derm'",
     "epidermis, dermis"),
    ({"motion": {"drive": "catapult"}}, "motion.drive", "catapult", "velocity"),
    ({"solver": {"rayleigh_mass_per_s": -1.0}}, "solver.rayleigh_mass_per_s", "-1.0", "greater than or equal to 0"),
]


@pytest.mark.parametrize("data,field,value,allowed", BAD, ids=[b[1] + ":" + b[3] for b in BAD])
def test_bad_scene_names_field_value_and_range(data, field, value, allowed):
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    text = str(err.value)
    line = next(ln for ln in text.splitlines()[1:] if ln.strip().startswith(field))
    assert value in line and allowed in line, text


def test_overrides_validate_like_the_file():
    s = load_scene(DEMOS / "paper.toml", ["needle.tip_radius_mm=0.01", "skin.layers.1.mu_MPa=[0.03]",
                                          'needle.shape="frustum"'])
    assert s.needle.tip_radius_mm == 0.01 and s.skin.layers[1].mu_MPa == [0.03] and s.needle.shape == "frustum"
    with pytest.raises(SceneError, match="needle.tip_radius_mm = -1"):
        load_scene(None, ["needle.tip_radius_mm=-1"])
    with pytest.raises(SceneError, match="expected section.key=value"):
        load_scene(None, ["needle.tip_radius_mm"])


def test_cli_reports_errors_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[needle]\ntip_radius_mm = 0.5\n[mesh]\nrefine = 100\n")
    for cmd in (["validate", str(bad)], ["run", str(bad), "--out", str(tmp_path / "o")]):
        p = subprocess.run([sys.executable, "-m", "skinfem", *cmd], capture_output=True, text=True)
        assert p.returncode == 2
        assert "Traceback" not in p.stderr
        assert "needle: tip_radius_mm = 0.5 must be < base_radius_mm = 0.1" in p.stderr
        assert "mesh.refine = 100: Input should be less than or equal to 16" in p.stderr
    assert not (tmp_path / "o").exists()  # nothing was built
    p = subprocess.run([sys.executable, "-m", "skinfem", "validate", str(tmp_path / "missing.toml")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "does not exist" in p.stderr
    bad.write_text("[needle\n")
    p = subprocess.run([sys.executable, "-m", "skinfem", "validate", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2 and "not valid TOML" in p.stderr


_values = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True),
                    st.text(max_size=5), st.lists(st.floats(-5, 5), max_size=3))
_fields = st.sampled_from([("needle", "tip_radius_mm"), ("needle", "shape"), ("skin", "radius_mm"),
                           ("mesh", "refine"), ("mesh", "degree"), ("motion", "velocity_mm_per_s"),
                           ("solver", "dt_min_s"), ("contact", "penalty_factor"), ("skin", "layers")])


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(_fields, _values, max_size=4))
def test_fuzzed_scenes_either_validate_or_raise_scene_error(changes):
    data: dict = {}
    for (section, key), value in changes.items():
        data.setdefault(section, {})[key] = value
    try:
        s = scene_from_dict(data)
    except SceneError as err:
        assert str(err).startswith("invalid scene:")
    else:
        assert isinstance(s, Scene)


def test_inertia_estimate_chooses_the_analysis():
    """The paper's 0.36 mm/s is quasi-static (v/c_s ~ 8e-5, ramp 0.1 s ~ 155 periods of 0.64 ms); a 1 m/s
    prescribed needle, an impact and a crack are dynamic; an override is kept and says what auto would choose."""
    from skinfem.regime import estimate

    r = estimate(load_scene(None))
    assert r.analysis == "quasi-static" and r.requested == "auto"
    c = (0.0226 / 1.1e-9) ** 0.5  # the dermis' shear wave speed, mm/s
    assert r.shear_wave_speed_mm_per_s == pytest.approx(c)
    assert r.mach == pytest.approx(0.36 / c)
    assert r.lowest_period_s == pytest.approx(4 * (0.075 / (4.0991 / 1.1e-9) ** 0.5 + 0.725 / c))
    assert estimate(load_scene(None, ["motion.velocity_mm_per_s=1000"])).analysis == "dynamic"
    assert estimate(load_scene(None, ['motion.drive="impact"', "motion.final_time_s=1e-4"])).analysis == "dynamic"
    cracked = ['skin.model="plane-strain"', "cohesive.enabled=true"]
    assert estimate(load_scene(None, cracked)).analysis == "hybrid"  # slow: quasi-static steps, snaps crossed
    assert estimate(load_scene(None, cracked + ["motion.velocity_mm_per_s=1000"])).analysis == "dynamic"
    forced = estimate(load_scene(None, ['solver.analysis="dynamic"']))
    assert forced.analysis == "dynamic" and "override" in forced.reason and "quasi-static" in forced.reason
    assert "v/c_s" in forced.describe()


def test_published_multi_term_ogden_laws_are_accepted():
    """Ogden's 1972 fit of Treloar's rubber data, mu = (0.63, 0.0012, -0.01) MPa with alpha = (1.3, 5.0, -2.0) in
    his convention, is mu_i alpha_i / 2 = (0.4095, 0.003, 0.01) MPa in the Abaqus convention used here: every term
    positive, so stable (the old rule mu_i alpha_i > 0 refused its negative exponent). Its initial shear modulus is
    sum mu_i = 0.4225 MPa."""
    mu_ogden, alpha = [0.63, 0.0012, -0.01], [1.3, 5.0, -2.0]
    mu = [m * a / 2 for m, a in zip(mu_ogden, alpha)]
    layer = {"name": "rubber", "thickness_mm": 0.8, "mu_MPa": mu, "alpha": alpha}
    s = scene_from_dict({"skin": {"layers": [layer]}})
    assert s.skin.layers[0].shear_modulus == pytest.approx(0.4225)
    with pytest.raises(SceneError, match="not Drucker-stable"):  # the same law with its small term's sign flipped
        scene_from_dict({"skin": {"layers": [{**layer, "mu_MPa": [mu[0], mu[1], -0.3]}]}})


def test_a_run_folder_written_before_the_drive_union_resumes(tmp_path):
    """A run's scene.toml from before the motion was a tagged union lists the other drive's fields with their
    defaults: they are dropped when the run is resumed; a value the old run ignored but a user had set is refused."""
    from skinfem.scene import load_run_scene

    old = load_scene(None).to_toml().replace(
        "[motion]\n", "[motion]\nneedle_mass_mg = 1.0\nimpact_velocity_mm_per_s = 1000.0\ndrive_force_N = 0.0\n")
    (tmp_path / "scene.toml").write_text(old)
    with pytest.raises(SceneError, match="a field of drive = 'impact'"):
        load_scene(tmp_path / "scene.toml")  # as a scene file: refused
    assert load_run_scene(tmp_path / "scene.toml") == load_scene(None)
    (tmp_path / "scene.toml").write_text(old.replace("needle_mass_mg = 1.0", "needle_mass_mg = 5.0"))
    with pytest.raises(SceneError, match="motion.needle_mass_mg = 5.0: a field of drive = 'impact'"):
        load_run_scene(tmp_path / "scene.toml")
