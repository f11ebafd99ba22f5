"""Tagged gmsh meshes: every tagged region has the measure the geometry says (exact for planar pieces, within
the polygonal approximation for curved ones), for every model kind."""

from __future__ import annotations

import math

import dolfinx
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from skinfem.mesh import FACETS, build, layer_tag
from skinfem.scene import load_scene

R, H, RC, TE = 0.3, 0.8, 0.025, 0.075


def _measure(model, integrand, measure):
    return MPI.COMM_WORLD.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(integrand * measure)), op=MPI.SUM)


@pytest.mark.parametrize("kind", ["axisymmetric", "plane-strain", "quarter", "half"])
def test_tagged_regions_have_the_right_size(kind):
    coarse = ["mesh.size_path_mm=0.01", "mesh.size_far_mm=0.1"]
    m = build(load_scene(None, [f'skin.model="{kind}"', "cohesive.depth_mm=0.1", *coarse]))
    X = ufl.SpatialCoordinate(m.mesh)
    dx = ufl.Measure("dx", m.mesh, subdomain_data=m.cell_tags)
    ds = ufl.Measure("ds", m.mesh, subdomain_data=m.facet_tags)
    if kind == "axisymmetric":
        w, frac = 2 * math.pi * X[0], 1.0  # volumes of revolution
        vol = lambda r, h: math.pi * r * r * h
        area = lambda r: math.pi * r * r
    elif kind == "plane-strain":
        w, frac = 1.0, 1.0  # areas of the x >= 0 half-section
        vol = lambda r, h: r * h
        area = lambda r: r
    else:
        w, frac = 1.0, (0.25 if kind == "quarter" else 0.5)
        vol = lambda r, h: frac * math.pi * r * r * h
        area = lambda r: frac * math.pi * r * r
    # in 3D circles become polygons: chords of length h lose at most theta^2/6 of the area, theta = h/r
    curved = (0.1 / R) ** 2 / 6 if m.kind == "3d" else 1e-12
    inner = (0.01 / RC) ** 2 / 6 if m.kind == "3d" else 1e-12
    assert _measure(m, w, dx((layer_tag(0, True),))) == pytest.approx(vol(RC, TE), rel=inner)
    assert _measure(m, w, dx((layer_tag(1, True),))) == pytest.approx(vol(RC, 0.1 - TE), rel=inner)
    assert _measure(m, w, dx((layer_tag(0), layer_tag(0, True)))) == pytest.approx(vol(R, TE), rel=curved)
    assert _measure(m, w, dx((layer_tag(1), layer_tag(1, True)))) == pytest.approx(vol(R, H - TE), rel=curved)
    assert _measure(m, w, ds(FACETS["top"])) == pytest.approx(area(R), rel=curved)
    assert _measure(m, w, ds(FACETS["bottom"])) == pytest.approx(area(R), rel=curved)
    sym = [n for n in m.symmetry if n.startswith("crack")]
    crack = sum(_measure(m, 1.0, ds(FACETS[n])) for n in sym)
    if m.kind == "3d":
        assert crack == pytest.approx(len(sym) * RC * 0.1 * (1 if kind == "quarter" else 2), rel=1e-9)
    else:
        assert crack == pytest.approx(0.1, rel=1e-9)  # the axis / symmetry line inside the cohesive region
    assert m.replicas == {"axisymmetric": 1, "plane-strain": 2, "quarter": 4, "half": 2}[kind]


def test_tip_zone_is_refined_to_its_size():
    """The cells near the top of the path have the tip zone's size, those further down the path's."""
    scene = load_scene(None, ['skin.model="plane-strain"', "mesh.size_path_mm=0.008", "mesh.size_tip_mm=0.002",
                              "mesh.tip_zone_radius_mm=0.02", "mesh.tip_zone_depth_mm=0.06"])
    m = build(scene)
    tdim = m.mesh.topology.dim
    cells = np.arange(m.mesh.topology.index_map(tdim).size_local, dtype=np.int32)
    x = dolfinx.mesh.compute_midpoints(m.mesh, tdim, cells)
    h = m.mesh.h(tdim, cells)  # longest edge

    def median(mask):
        values = m.mesh.comm.allgather(h[mask])
        return float(np.median(np.concatenate(values)))

    in_zone = (x[:, 0] < 0.015) & (x[:, 1] > -0.05)
    on_path = (x[:, 0] < 0.015) & (x[:, 1] < -0.085) & (x[:, 1] > -0.115)
    assert 0.8 * 0.002 <= median(in_zone) <= 1.4 * 0.002  # gmsh's target is an edge length
    assert 0.8 * 0.008 <= median(on_path) <= 1.4 * 0.008
    default = build(load_scene(None, ['skin.model="plane-strain"', "mesh.size_path_mm=0.008"]))
    assert m.mesh.topology.index_map(tdim).size_global > default.mesh.topology.index_map(tdim).size_global


def test_whole_symmetry_plane_as_crack():
    """cohesive.radius_mm = skin radius: the whole plane x = 0 of the quarter model is crack face, none of it a
    plain symmetry face, and there is no cohesive wall."""
    m = build(load_scene(None, ['skin.model="quarter"', f"cohesive.radius_mm={R}", "mesh.size_path_mm=0.02",
                                "mesh.size_far_mm=0.15"]))
    ds = ufl.Measure("ds", m.mesh, subdomain_data=m.facet_tags)
    assert _measure(m, 1.0, ds(FACETS["crack_x"])) == pytest.approx(R * H, rel=1e-9)
    assert _measure(m, 1.0, ds(FACETS["sym_x"])) == 0.0
    assert _measure(m, 1.0, ds(FACETS["cohesive_wall"])) == 0.0
