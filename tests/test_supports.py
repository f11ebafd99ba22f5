"""The skin's lateral support (``skin.sides``): fixed, or sliding along the side (a symmetry plane).

Kinematics: a sliding side holds the displacement normal to it and nothing else; a fixed one holds all of it; the
base is fixed either way. Mechanics: a sliding side is a softer support than a fixed one, so on a narrow block the
needle needs less force to the same depth; on a block wide against the contact (2 mm for a contact radius of about
10 um) the side is too far away to matter and the two agree; in both the supports carry the needle's force (the
bottom alone when the side slides). Units mm, N."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import half_space
from mpi4py import MPI


@pytest.mark.parametrize("model", ["axisymmetric", "plane-strain"])
def test_a_sliding_side_holds_only_the_normal_displacement(model):
    import dolfinx

    from skinfem import mesh as meshing
    from skinfem.mesh import FACETS
    from skinfem.problem import Problem

    held = {}
    for sides in ("fixed", "sliding"):
        scene = half_space(model=model, h=0.02, size=0.3, skin=dict(sides=sides))
        problem = Problem(scene, meshing.build(scene, MPI.COMM_WORLD))
        u = dolfinx.fem.Function(problem.V)
        u.interpolate(lambda x: np.vstack([0.01 + 0.0 * x[0], -0.02 + 0.0 * x[0]]))
        for bc in problem.bcs:
            bc.set(u.x.array)
        ft, fdim = problem.model.facet_tags, problem.model.mesh.topology.dim - 1
        subs = [problem.V.sub(c).collapse() for c in (0, 1)]

        def dofs(name, c):  # the dofs of component c on the named facets, in the mixed space's numbering
            return np.asarray(subs[c][1])[dolfinx.fem.locate_dofs_topological(subs[c][0], fdim, ft.find(FACETS[name]))]

        for name in ("lateral", "bottom"):  # the side's own dofs: the corner with the base is the base's
            values = [u.x.array[np.setdiff1d(dofs(name, c), dofs("bottom", c)) if name == "lateral" else dofs(name, c)]
                      for c in (0, 1)]
            assert all(len(v) > 0 for v in values)
            held[sides, name] = [float(np.abs(v).max()) for v in values], [float(np.abs(v).min()) for v in values]
    assert held["fixed", "lateral"][0] == [0.0, 0.0] and held["fixed", "bottom"][0] == [0.0, 0.0]
    assert held["sliding", "bottom"][0] == [0.0, 0.0]
    (normal, along), (_, along_min) = held["sliding", "lateral"]
    assert normal == 0.0 and along == pytest.approx(0.02) and along_min == pytest.approx(0.02)


def _indent(size: float, sides: str) -> dict:
    from skinfem.simulation import run

    scene = half_space(depth=0.008, h=0.004, size=size, skin=dict(sides=sides))
    return run(scene, None, log=lambda m: None).rows[-1]


def test_a_sliding_side_is_the_softer_support_and_far_away_neither_matters():
    narrow = {sides: _indent(0.15, sides) for sides in ("fixed", "sliding")}
    wide = {sides: _indent(2.0, sides) for sides in ("fixed", "sliding")}
    for rows in (narrow, wide):
        for row in rows.values():  # quasi-static: the supports carry the needle's force
            assert row["support_reaction_N"] == pytest.approx(row["reaction_force_N"], rel=1e-6)
    f_fixed, f_sliding = narrow["fixed"]["reaction_force_N"], narrow["sliding"]["reaction_force_N"]
    assert f_sliding < 0.995 * f_fixed
    assert wide["sliding"]["reaction_force_N"] == pytest.approx(wide["fixed"]["reaction_force_N"], rel=2e-3)


def test_a_sliding_side_over_default_compressibility_is_warned_of():
    from skinfem.preflight import warnings
    from skinfem.scene import load_scene

    deep = Path(__file__).resolve().parent.parent / "demos" / "deep_insertion.toml"
    sliding = [w for w in warnings(load_scene(deep, ['skin.sides="sliding"'])) if "skin.sides" in w]
    assert len(sliding) == 1 and "stratum_corneum, viable_epidermis, dermis, hypodermis" in sliding[0]
    given = [f"skin.layers.{i}.bulk_modulus_MPa=1.0" for i in range(4)]
    assert not [w for w in warnings(load_scene(deep, ['skin.sides="sliding"'] + given)) if "skin.sides" in w]
    assert not [w for w in warnings(load_scene(deep, [])) if "skin.sides" in w]
