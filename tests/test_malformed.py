"""A corpus of malformed inputs, each refused before any mesh is built with one line that names the field, the
value and what is allowed: wrong types (no bool or string read as a number), non-finite numbers, magnitudes outside
the schema's physical bounds, unstable Ogden laws, inconsistent sections, bad ``--set`` paths, file problems,
PETSc options PETSc refuses or no solver reads, and scenes over the cost budget."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from skinfem.preflight import preflight
from skinfem.scene import SceneError, load_scene, scene_from_dict

INF, NAN = float("inf"), float("nan")


def layer(**kw) -> dict:
    return {"skin": {"layers": [{"name": "a", "thickness_mm": 0.5, "mu_MPa": [0.1], "alpha": [2.0], **kw}]}}


# (scene as a dict, the substrings its message must hold)
DICTS = [
    # non-finite numbers
    ({"contact": {"penalty_N_per_mm3": INF}}, ["contact.penalty_N_per_mm3 = inf", "finite number"]),
    ({"contact": {"penalty_factor": NAN}}, ["contact.penalty_factor = nan", "finite number"]),
    (layer(bulk_modulus_MPa=INF), ["skin.layers.0.bulk_modulus_MPa = inf", "finite number"]),
    (layer(mu_MPa=[INF]), ["skin.layers.0.mu_MPa.0 = inf", "finite number"]),
    (layer(alpha=[NAN]), ["skin.layers.0.alpha.0 = nan", "finite number"]),
    ({"needle": {"tip_radius_mm": INF}}, ["needle.tip_radius_mm = inf", "finite number"]),
    ({"motion": {"velocity_mm_per_s": -INF}}, ["motion.velocity_mm_per_s = -inf", "finite number"]),
    ({"solver": {"dt_min_s": NAN}}, ["solver.dt_min_s = nan", "finite number"]),
    ({"cohesive": {"stiffness_N_per_mm3": INF}}, ["cohesive.stiffness_N_per_mm3 = inf", "finite number"]),
    ({"skin": {"radius_mm": NAN}}, ["skin.radius_mm = nan", "finite number"]),
    (layer(thickness_mm=INF), ["skin.layers.0.thickness_mm = inf", "finite number"]),
    ({"motion": {"final_time_s": INF}}, ["motion.final_time_s = inf", "finite number"]),
    # booleans and strings are not numbers, floats are not integers
    ({"mesh": {"degree": True}}, ["mesh.degree = True", "valid integer"]),
    ({"motion": {"velocity_mm_per_s": True}}, ["motion.velocity_mm_per_s = True", "valid number"]),
    ({"mesh": {"refine": False}}, ["mesh.refine = False", "valid number"]),
    ({"needle": {"tip_radius_mm": "0.02"}}, ["needle.tip_radius_mm = '0.02'", "valid number"]),
    ({"mesh": {"degree": "2"}}, ["mesh.degree = '2'", "valid integer"]),
    ({"mesh": {"degree": 2.0}}, ["mesh.degree = 2.0", "valid integer"]),
    (layer(mu_MPa=["4.0"]), ["skin.layers.0.mu_MPa.0 = '4.0'", "valid number"]),
    (layer(alpha=[True]), ["skin.layers.0.alpha.0 = True", "valid number"]),
    ({"output": {"xdmf": "yes"}}, ["output.xdmf = 'yes'", "valid boolean"]),
    ({"cohesive": {"enabled": 1}}, ["cohesive.enabled = 1", "valid boolean"]),
    ({"cohesive": {"planes": 1.0}}, ["cohesive.planes = 1.0", "valid integer"]),
    ({"cohesive": {"enabled": True, "notch_depth_mm": 0.01}}, ["cohesive.notch_depth_mm", "axisymmetric"]),
    ({"skin": {"model": "plane-strain"}, "cohesive": {"enabled": True, "notch_depth_mm": 0.9}},
     ["cohesive.notch_depth_mm = 0.9", "< cohesive.depth_mm = 0.8"]),
    ({"cohesive": {"notch_depth_mm": -0.01}}, ["cohesive.notch_depth_mm = -0.01", "greater than or equal to 0"]),
    ({"cohesive": {"enabled": True, "mechanism": "crack-planes"}},
     ["cohesive.mechanism = 'crack-planes'", "axisymmetric model has none"]),
    ({"cohesive": {"mechanism": "erosion"}}, ["cohesive.mechanism = 'erosion'", "'crack-planes'"]),
    ({"needle": {"shape": "frustum", "base_radius_mm": 0.02}}, ["tip_radius_mm = 0.02 must be < base_radius_mm"]),
    ({"solver": {"max_iterations": 25.0}}, ["solver.max_iterations = 25.0", "valid integer"]),
    ({"solver": {"max_cutbacks": "10"}}, ["solver.max_cutbacks = '10'", "valid integer"]),
    ({"title": 3}, ["title = 3", "valid string"]),
    ({"skin": {"model": 2}}, ["skin.model = 2", "axisymmetric"]),
    ({"skin": {"layers": "epidermis"}}, ["skin.layers = 'epidermis'", "valid list"]),
    ({"skin": {"layers": [3]}}, ["skin.layers.0 = 3", "dictionary or instance of Layer"]),
    ({"skin": {"layers": [{"name": "a", "mu_MPa": [0.1], "alpha": [2.0]}]}},
     ["skin.layers.0.thickness_mm", "Field required"]),
    (layer(prony={"g": 0.2, "tau_s": 1.0}), ["skin.layers.0.prony", "valid list"]),
    ({"solver": {"petsc_options": ["ksp_type", "cg"]}}, ["solver.petsc_options", "valid dictionary"]),
    ({"needle": 0.02}, ["needle = 0.02", "dictionary or instance of Needle"]),
    ({"motion": {"drive": True}}, ["motion.drive = True", "'velocity' or 'impact'"]),
    ({"mesh": {"ogden_evaluation": "numeric"}}, ["mesh.ogden_evaluation = 'numeric'", "'pointwise' or 'symbolic'"]),
    # magnitudes outside the schema's physical bounds
    (layer(mu_MPa=[1e30]), ["mu_MPa[0] = 1e+30", "allowed 0 < |mu| <= 1000 MPa"]),
    (layer(mu_MPa=[0.1, 0.0], alpha=[2.0, 4.0]), ["mu_MPa[1] = 0.0", "allowed 0 < |mu|"]),
    (layer(thickness_mm=1e9), ["skin.layers.0.thickness_mm = 1000000000.0", "less than or equal to 100"]),
    ({"skin": {"radius_mm": 1e3}}, ["skin.radius_mm = 1000.0", "less than or equal to 50"]),
    ({"motion": {"velocity_mm_per_s": 1e7}}, ["motion.velocity_mm_per_s = 10000000.0", "less than or equal to"]),
    ({"contact": {"penalty_N_per_mm3": 1e20}}, ["contact.penalty_N_per_mm3 = 1e+20", "less than or equal to 1e+12"]),
    ({"cohesive": {"normal_toughness_J_per_m2": 1e9}}, ["cohesive.normal_toughness_J_per_m2", "less than or equal"]),
    ({"cohesive": {"shear_strength_MPa": 1e5}}, ["cohesive.shear_strength_MPa = 100000.0", "less than or equal"]),
    ({"solver": {"dt_max_s": 1e9}}, ["solver.dt_max_s = 1000000000.0", "less than or equal to 10000"]),
    ({"motion": {"final_time_s": 1e9}}, ["motion.final_time_s = 1000000000.0", "less than or equal"]),
    ({"motion": {"ramp_time_s": 1e6}}, ["motion.ramp_time_s = 1000000.0", "less than or equal"]),
    ({"mesh": {"size_far_mm": 100.0}}, ["mesh.size_far_mm = 100.0", "less than or equal to 10"]),
    ({"mesh": {"size_path_mm": 5.0}}, ["mesh.size_path_mm = 5.0", "less than or equal to 1"]),
    ({"mesh": {"refine": 100}}, ["mesh.refine = 100", "less than or equal to 16"]),
    ({"mesh": {"refine": 0.01}}, ["mesh.refine = 0.01", "greater than or equal to 0.125"]),
    ({"solver": {"atol": 10.0}}, ["solver.atol = 10.0", "less than or equal to 1"]),
    ({"solver": {"rtol": 1.0}}, ["solver.rtol = 1.0", "less than 1"]),
    ({"solver": {"dt_min_s": 0.0}}, ["solver.dt_min_s = 0.0", "greater than or equal to 1e-15"]),
    ({"motion": {"drive": "impact", "final_time_s": 1e-4, "needle_mass_mg": 1e9}},
     ["motion.needle_mass_mg = 1000000000.0", "less than or equal"]),
    ({"skin": {"model": "quarter", "sides": "sliding"}}, ["skin.sides = 'sliding'", "'quarter'", "'axisymmetric'"]),
    ({"skin": {"sides": "clamped"}}, ["skin.sides = 'clamped'", "'fixed'", "'sliding'"]),
    ({"skin": {"model": "quarter"}, "cohesive": {"enabled": True, "mechanism": "consumed-core", "planes": 2}},
     ["cohesive.planes = 2", "not on a consumed core"]),
    # a field of the other drive: an impact's mass on a prescribed motion, a prescribed speed on an impact
    ({"motion": {"needle_mass_mg": 5.0}},
     ["motion.needle_mass_mg = 5.0", "drive = 'impact', not of drive = 'velocity'"]),
    ({"motion": {"drive": "impact", "final_time_s": 1e-4, "velocity_mm_per_s": 1.0}},
     ["motion.velocity_mm_per_s = 1.0", "drive = 'velocity', not of drive = 'impact'"]),
    ({"contact": {"friction_coefficient": 5.0}}, ["contact.friction_coefficient = 5.0", "less than or equal to 2"]),
    ({"contact": {"friction_coefficient": -0.1}}, ["contact.friction_coefficient = -0.1", "greater than or equal"]),
    ({"contact": {"friction_slip_mm": 1.0}}, ["contact.friction_slip_mm = 1.0", "less than or equal to 0.01"]),
    ({"output": {"interval_s": 1e-12}, "motion": {"final_depth_mm": 0.1}},
     ["output.interval_s = 1e-12", "field outputs", "allowed at most 10000"]),
    ({"title": "x" * 300}, ["title", "at most 200 characters"]),
    (layer(label=""), ["skin.layers.0.label = ''", "at least 1 character"]),
    (layer(label="y" * 100), ["skin.layers.0.label", "at most 80 characters"]),
    (layer(prony=[{"g": 0.3, "tau_s": 1e9}]), ["skin.layers.0.prony.0.tau_s", "less than or equal to 1e+06"]),
    (layer(density_t_per_mm3=1.0), ["skin.layers.0.density_t_per_mm3 = 1.0", "less than or equal to 1e-07"]),
    # the Ogden law: stability (Abaqus convention) and the moduli
    (layer(mu_MPa=[0.5, -0.3], alpha=[2.0, 8.0]), ["not Drucker-stable", "every mu_i > 0"]),
    (layer(mu_MPa=[-0.1], alpha=[2.0]), ["sum(mu_MPa) = -0.1", "initial shear modulus must be > 0"]),
    (layer(mu_MPa=[0.2, -0.15], alpha=[-2.0, -6.0]), ["not Drucker-stable"]),
    (layer(alpha=[0.0]), ["alpha[0] = 0.0", "allowed 0 < |alpha| <= 50"]),
    (layer(alpha=[100.0]), ["alpha[0] = 100.0", "allowed 0 < |alpha| <= 50"]),
    (layer(mu_MPa=[0.1, 0.2]), ["mu_MPa has 2 terms but alpha has 1"]),
    (layer(bulk_modulus_MPa=0.01), ["bulk_modulus_MPa = 0.01", "2/3 ... 100000 x the initial shear modulus"]),
    (layer(bulk_modulus_MPa=1e5), ["bulk_modulus_MPa = 100000", "Poisson's ratio"]),
    (layer(mu_MPa=[0.1] * 7, alpha=[2.0] * 7), ["skin.layers.0.mu_MPa", "at most 6 items"]),
    (layer(name="stratum corneum"), ["skin.layers.0.name = 'stratum corneum'", "identifier", "label"]),
    (layer(name="1st"), ["skin.layers.0.name = '1st'", "identifier"]),
    (layer(prony=[{"g": 1.0, "tau_s": 1.0}]), ["skin.layers.0.prony.0.g = 1.0", "less than 1"]),
    ({"skin": {"layers": []}}, ["skin.layers", "at least 1 item"]),
    ({"skin": {"layers": [layer()["skin"]["layers"][0]] * 2}}, ["layer names ['a', 'a'] must be unique"]),
    # sections that do not fit together
    ({"needle": {"base_radius_mm": 0.5}}, ["needle.base_radius_mm = 0.5 must be < skin.radius_mm = 0.3"]),
    ({"skin": {"model": "quarter"}, "cohesive": {"enabled": True, "mechanism": "consumed-core",
                                                 "core_criterion": "griffith"}},
     ["cohesive.core_criterion = 'griffith' acts in the axisymmetric and plane-strain", "'quarter'"]),
    ({"cohesive": {"enabled": True, "core_length_mm": 0.01}},
     ["cohesive.core_length_mm = 0.01", "core_criterion = 'nonlocal' only, not 'local'"]),
    ({"cohesive": {"core_criterion": "nonlocal", "core_length_mm": -0.01}},
     ["cohesive.core_length_mm = -0.01", "greater than 0"]),
    ({"skin": {"model": "half"}, "cohesive": {"enabled": True, "core_criterion": "nonlocal"}},
     ["cohesive.core_criterion = 'nonlocal' acts on a consumed core only", "'half'"]),
    ({"needle": {"backing_radius_mm": 0.05}}, ["backing_radius_mm = 0.05 must be > base_radius_mm = 0.1"]),
    ({"needle": {"backing_radius_mm": 0.4}}, ["needle.backing_radius_mm = 0.4 must be <= skin.radius_mm = 0.3"]),
    ({"needle": {"backing_radius_mm": -1.0}}, ["needle.backing_radius_mm", "greater than 0"]),
    ({"solver": {"dt_min_s": 0.1, "dt_max_s": 0.01}}, ["solver.dt_min_s = 0.1 must be < dt_max_s = 0.01"]),
    ({"solver": {"stall_iterations": 25}}, ["solver.stall_iterations = 25 must be < solver.max_iterations = 25"]),
    ({"solver": {"stall_iterations": -1}}, ["solver.stall_iterations = -1", "greater than or equal to 0"]),
    ({"solver": {"step_growth": 1.0}}, ["solver.step_growth = 1.0", "greater than 1"]),
    ({"solver": {"locate_erosion": "first"}}, ["solver.locate_erosion = 'first' acts on a consumed core"]),
    ({"solver": {"line_search": "full-or-secant", "petsc_options": {"snes_linesearch_type": "l2"}}},
     ["solver.line_search = 'full-or-secant'", "snes_linesearch_type = 'l2'", "both name the line search"]),
    ({"solver": {"line_search": "l2"}}, ["solver.line_search = 'l2'", "'secant'", "'full-or-secant'"]),
    ({"solver": {"locate_erosion": "all"}}, ["solver.locate_erosion = 'all'", "'first'", "'every'"]),
    ({"cohesive": {"enabled": True, "core_criterion": "griffith"}, "solver": {"locate_erosion": "every"}},
     ["solver.locate_erosion = 'every'", "not 'griffith'"]),
    ({"cohesive": {"enabled": True}, "solver": {"locate_erosion": "first", "analysis": "hybrid"}},
     ["solver.locate_erosion = 'first'", "not 'hybrid'"]),
    ({"needle": {"length_mm": 0.01}}, ["length_mm = 0.01 must exceed the tip radius"]),
    ({"cohesive": {"depth_mm": 5.0}}, ["cohesive.depth_mm = 5.0 must be <= skin depth"]),
    ({"unknown_section": {}}, ["unknown_section", "unknown key"]),
    ({"mesh": {"sizepath_mm": 0.004}}, ["mesh.sizepath_mm", "unknown key"]),
    (layer(shear_modulus=1.0), ["skin.layers.0.shear_modulus", "unknown key"]),
]

# (overrides, the substrings its message must hold)
OVERRIDES = [
    (["needle.tip_radius_mm"], ["expected section.key=value"]),
    (["=0.1"], ["empty key"]),
    (["needle..tip_radius_mm=0.1"], ["empty key"]),
    (["skin.layers.5.mu_MPa=[1.0]"], ["skin.layers has 2 entries, indexed 0 ... 1, not '5'"]),
    (["skin.layers.dermis.mu_MPa=[1.0]"], ["skin.layers has 2 entries", "not 'dermis'"]),
    (["skin.layers.-1.mu_MPa=[1.0]"], ["not '-1'"]),
    (["skin.radius_mm=0.3", "skin.radius_mm.x=1"], ["skin.radius_mm is a value (0.3), not a section"]),
    (['title="a"', "title.x=1"], ["title is a value ('a'), not a section"]),
    (["skin.layers.0.name.x=1"], ["skin.layers.0.name is a value ('epidermis'), not a section"]),
    (["motion.velocity_mm_per_s=true"], ["motion.velocity_mm_per_s = True", "valid number"]),
    (["motion.velocity_mm_per_s=fast"], ["motion.velocity_mm_per_s = 'fast'", "valid number"]),
    (["mesh.degree=2.0"], ["mesh.degree = 2.0", "valid integer"]),
    (["needle.tip_radius_mm=inf"], ["needle.tip_radius_mm = inf", "finite number"]),
    (["needle.tip_radius_mm=nan"], ["needle.tip_radius_mm = nan", "finite number"]),
    (["skin.layers.0.mu_MPa=4.0"], ["skin.layers.0.mu_MPa = 4.0", "valid list"]),
    (["needle.tip_radius_mm.x=1"], ["needle.tip_radius_mm", "valid number"]),
    (["solver.petsc_options=3"], ["solver.petsc_options = 3", "valid dictionary"]),
    (["skin.layerz.0.mu_MPa=[1.0]"], ["skin.layerz", "unknown key"]),
]

# (file bytes, the substrings its message must hold); None: a directory
FILES = [
    (b"", ["is empty"]),
    (b"   \n\n", ["is empty"]),
    (b"\xff\xfe[needle]\n", ["is not UTF-8 text", "byte 0"]),
    ("[needle]\ntitle = 'caf\u00e9'\n".encode("latin-1"), ["is not UTF-8 text"]),
    (b"[needle\n", ["is not valid TOML"]),
    (b"needle = \n", ["is not valid TOML"]),
    (b"[needle]\ntip_radius_mm = 0.02\n[needle]\n", ["is not valid TOML"]),
    (None, ["is a directory, not a TOML file"]),
]

# (scene dict, the substrings of the preflight's message): PETSc options and the cost budget
PREFLIGHT = [
    ({"solver": {"petsc_options": {"ksp_typo": "gmres"}}}, ["solver.petsc_options.ksp_typo = 'gmres'",
                                                           "no PETSc solver object reads"]),
    ({"solver": {"petsc_options": {"pc_type": "nosuch"}}}, ["pc_type = 'nosuch'", "unknown type"]),
    ({"solver": {"petsc_options": {"snes_max_it": -5}}}, ["snes_max_it = -5", "out of range"]),
    ({"solver": {"petsc_options": {"mat_mumps_icntl_14": "lots"}}}, ["mat_mumps_icntl_14 = 'lots'", "PETSc refused"]),
    ({"solver": {"petsc_options": {"snes_linesearch_typ": "l2"}}}, ["snes_linesearch_typ", "no PETSc solver"]),
    ({"skin": {"model": "quarter"}, "mesh": {"size_path_mm": 0.001, "size_far_mm": 0.01}},
     ["too costly", "dofs", "--force"]),
    ({"skin": {"model": "half", "radius_mm": 5.0}, "mesh": {"size_far_mm": 0.02}}, ["too costly", "cells"]),
]


@pytest.mark.parametrize("data,expected", DICTS, ids=[str(i) for i in range(len(DICTS))])
def test_malformed_scene_is_refused_naming_field_value_and_range(data, expected):
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    text = str(err.value)
    line = next((ln for ln in text.splitlines()[1:] if all(e in ln for e in expected)), None)
    assert line is not None, text


@pytest.mark.parametrize("overrides,expected", OVERRIDES, ids=[str(i) for i in range(len(OVERRIDES))])
def test_malformed_override_is_refused(overrides, expected):
    with pytest.raises(SceneError) as err:
        load_scene(None, overrides)
    assert all(e in str(err.value) for e in expected), str(err.value)


@pytest.mark.parametrize("content,expected", FILES, ids=[str(i) for i in range(len(FILES))])
def test_malformed_file_is_refused(content, expected, tmp_path):
    path = tmp_path / "scene.toml"
    path.mkdir() if content is None else path.write_bytes(content)
    with pytest.raises(SceneError) as err:
        load_scene(path)
    assert all(e in str(err.value) for e in expected), str(err.value)


def test_devices_and_missing_files_are_named():
    with pytest.raises(SceneError, match="not a regular file"):
        load_scene("/dev/null")
    with pytest.raises(SceneError, match="does not exist"):
        load_scene("/nonexistent/scene.toml")


@pytest.mark.parametrize("data,expected", PREFLIGHT, ids=[str(i) for i in range(len(PREFLIGHT))])
def test_preflight_refuses_before_meshing(data, expected):
    scene = scene_from_dict(data)
    with pytest.raises(SceneError) as err:
        preflight(scene)
    assert all(e in str(err.value) for e in expected), str(err.value)


def test_forced_cost_passes_and_good_options_pass():
    assert preflight(scene_from_dict(PREFLIGHT[-1][0]), force=True).cells > 3e6
    assert preflight(scene_from_dict({"solver": {"petsc_options": {"ksp_type": "cg", "pc_type": "gamg"}}}))


def test_locating_an_onset_in_the_hybrid_analysis_auto_chooses_is_refused_before_meshing(monkeypatch):
    """'auto' chooses the hybrid analysis for a slow needle into a skin that breaks, which erodes within a step, so
    an onset to locate is refused with the scene, before the mesh (which would fail this test)."""
    from skinfem import simulation

    monkeypatch.setattr(simulation.meshing, "build", lambda *a: pytest.fail("meshed"))
    with pytest.raises(SceneError, match="solver.analysis = 'auto' chose 'hybrid'"):
        simulation.run(scene_from_dict({"cohesive": {"enabled": True}, "solver": {"locate_erosion": "first"}}))


def test_an_onset_located_at_a_lagging_alpha_level_is_warned_of():
    """Generalized-alpha with rho_inf > 0 balances the step at its alpha-level, af = rho/(rho + 1) of the step before
    its end, where the onset's criterion is read: a located breakthrough is then known to that share of its step."""
    from skinfem.preflight import warnings

    base = {"cohesive": {"enabled": True}, "solver": {"analysis": "dynamic", "locate_erosion": "first"}}
    lagging = [w for w in warnings(scene_from_dict(base)) if "solver.locate_erosion" in w]
    assert len(lagging) == 1 and "0.333 of the step" in lagging[0]  # rho_inf = 0.5 by default
    base["solver"]["rho_infinity"] = 0.0
    assert not [w for w in warnings(scene_from_dict(base)) if "solver.locate_erosion" in w]


def test_corpus_is_large():
    assert len(DICTS) + len(OVERRIDES) + len(FILES) + 2 + len(PREFLIGHT) >= 100


def test_cli_refuses_without_traceback(tmp_path):
    """The command line: exit 2, the message, no traceback, nothing built, for a sample of the corpus."""
    cases = [(["--set", "mesh.degree=true"], "mesh.degree = True"),
             (["--set", "solver.petsc_options={ksp_typo = 'cg'}"], "ksp_typo"),
             (["--set", "skin.layers.7.mu_MPa=[1.0]"], "skin.layers has 2 entries")]
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff")
    for args, expected in cases + [([str(bad)], "not UTF-8")]:
        out = tmp_path / "o"
        p = subprocess.run([sys.executable, "-m", "skinfem", "run", *args, "--out", str(out)],
                           capture_output=True, text=True, cwd=Path(__file__).resolve().parent.parent)
        assert p.returncode == 2 and expected in p.stderr and "Traceback" not in p.stderr, p.stderr
        assert not out.exists()
