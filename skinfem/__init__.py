"""skinfem: microneedle insertion into layered skin, on FEniCSx.

Units everywhere: mm, N, MPa, s, t/mm^3. Data flows one way::

    scene (TOML) -> Scene -> mesh (gmsh, tagged) -> Problem (UFL energy) -> stepper (SNES) -> outputs
"""

from .scene import Scene, SceneError, load_scene

__all__ = ["Scene", "SceneError", "load_scene", "run"]
__version__ = "0.1.0"


def run(scene, out=None, **kw):
    """Run a validated scene (see :func:`skinfem.run.run`)."""
    from .run import run as _run

    return _run(scene, out, **kw)
