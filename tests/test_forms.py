"""A scene's numbers reach the forms as dolfinx Constants, not as literals in the generated code: scenes that differ
only in numbers (the needle's dimensions, the contact penalty, the mesh size that scales it, a layer's bulk
modulus, the cohesive law's strength and toughness, the friction coefficient) assemble with the same compiled
kernels, so a study or a sweep compiles its forms once. A change of structure (another needle shape) compiles
other kernels, and the numbers still act: the same kernels give another energy."""

from __future__ import annotations

import pytest
import ufl
from mpi4py import MPI

from skinfem import mesh as meshing
from skinfem.assembly import assemble_scalar, compile_form
from skinfem.problem import Problem
from skinfem.scene import load_scene

BASE = ['skin.model="plane-strain"', "cohesive.enabled=true", "contact.friction_coefficient=0.3",
        "mesh.size_path_mm=0.02", "mesh.size_far_mm=0.1", "mesh.fine_radius_mm=0.04", "output.xdmf=false"]
NUMBERS = ["needle.tip_radius_mm=0.025", "needle.base_radius_mm=0.08", "contact.penalty_factor=80",
           "mesh.size_path_mm=0.016", "skin.layers.1.bulk_modulus_MPa=0.5", "cohesive.normal_strength_MPa=0.9",
           "cohesive.normal_toughness_J_per_m2=20", "contact.friction_coefficient=0.1"]


def _forms(overrides: list[str]):
    """The compiled strain + contact energy and the non-conservative work (cohesive, friction) of a scene, with the
    needle 10 um into the skin."""
    scene = load_scene(None, BASE + overrides)
    problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
    problem.tip.value = -0.01
    v = ufl.TestFunction(problem.V)
    return compile_form(problem.energy(problem.u)), compile_form(problem.work(problem.u, v))


def _modules(forms) -> list[str]:
    return [f.module.__name__ for f in forms]


def test_scenes_that_differ_in_numbers_share_compiled_kernels():
    a, b = _forms([]), _forms(NUMBERS)
    assert _modules(a) == _modules(b)
    # the Constants act: the penalty energy of the needle pressed into the flat surface differs
    ea, eb = assemble_scalar(a[0]), assemble_scalar(b[0])
    assert ea > 0 and eb > 0 and eb != pytest.approx(ea, rel=1e-3)


def test_another_needle_shape_compiles_other_kernels():
    a, b = _forms([]), _forms(['needle.shape="frustum"'])
    assert _modules(a)[0] != _modules(b)[0]
