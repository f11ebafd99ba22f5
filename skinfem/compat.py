"""Every dolfinx / petsc4py version difference skinfem depends on, and nowhere else.

Written for Debian 13's dolfinx 0.9 and PETSc 3.22; later releases moved the gmsh reader (``dolfinx.io.gmsh``
from 0.10) and changed ``model_to_mesh``'s return value.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os

import dolfinx
from petsc4py import PETSc

DOLFINX_VERSION = tuple(int(x) for x in dolfinx.__version__.split(".")[:2])
if DOLFINX_VERSION < (0, 9):
    raise ImportError(f"skinfem needs dolfinx >= 0.9, found {dolfinx.__version__}: run it through env/run")

try:  # dolfinx >= 0.10
    from dolfinx.io import gmsh as gmshio  # type: ignore[attr-defined]
except ImportError:  # dolfinx 0.9
    from dolfinx.io import gmshio  # noqa: F401


def model_to_mesh(model, comm, rank: int, gdim: int, partitioner):
    """gmsh model -> (mesh, cell_tags, facet_tags) on every rank."""
    out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim, partitioner=partitioner)
    if hasattr(out, "mesh"):  # dolfinx >= 0.10 returns a MeshData named tuple
        return out.mesh, out.cell_tags, out.facet_tags
    return out[0], out[1], out[2]


def _petsc_library():
    import petsc4py

    try:  # the library petsc4py loaded (the same options database), else where PETSc is installed
        with open("/proc/self/maps") as f:
            loaded = sorted({line.split()[-1] for line in f if "libpetsc" in line and ".so" in line})
    except OSError:
        loaded = []
    cfg = petsc4py.get_config()
    candidates = glob.glob(os.path.join(cfg["PETSC_DIR"], cfg.get("PETSC_ARCH", ""), "lib", "libpetsc*.so*"))
    found = [ctypes.util.find_library("petsc_real") or "", ctypes.util.find_library("petsc") or ""]
    for path in loaded + sorted(candidates) + found:
        if path:
            try:
                lib = ctypes.CDLL(path)
                lib.SNESSetFunctionDomainError.argtypes = [ctypes.c_void_p]
                return lib
            except (OSError, AttributeError):
                continue
    return None


_LIBPETSC = _petsc_library()


def snes_set_function_domain_error(snes: PETSc.SNES) -> bool:
    """Tell SNES the current iterate is outside the residual's domain (det F <= 0), so its line search backs off.
    petsc4py 3.22 does not wrap ``SNESSetFunctionDomainError``; call it through ctypes. Returns False if unavailable."""
    if hasattr(snes, "setFunctionDomainError"):
        snes.setFunctionDomainError()
        return True
    if _LIBPETSC is None:
        return False
    _LIBPETSC.SNESSetFunctionDomainError(ctypes.c_void_p(snes.handle))
    return True


def snes_set_lag_preconditioner(snes: PETSc.SNES, lag: int, persists: bool | None = None) -> None:
    """``SNESSetLagPreconditioner`` (-2: rebuild at the next Jacobian, then keep it; -1: keep) and, if given,
    ``SNESSetLagPreconditionerPersists`` (keep it across solves). petsc4py 3.22 wraps neither."""
    if hasattr(snes, "setLagPreconditioner"):
        snes.setLagPreconditioner(lag)
        if persists is not None:
            snes.setLagPreconditionerPersists(persists)
        return
    if _LIBPETSC is None:
        raise RuntimeError("the PETSc library was not found: solver.factorisation = 'reused' is not available")
    _LIBPETSC.SNESSetLagPreconditioner(ctypes.c_void_p(snes.handle), ctypes.c_int(lag))
    if persists is not None:
        _LIBPETSC.SNESSetLagPreconditionerPersists(ctypes.c_void_p(snes.handle), ctypes.c_int(int(persists)))


def petsc_option_used(name: str) -> bool | None:
    """PETSc's ``PetscOptionsUsed`` for the option ``name`` (with its prefix, no dash): whether a PETSc object read
    it; None where the library cannot be called. petsc4py 3.22 does not wrap it."""
    if _LIBPETSC is None:
        return None
    flag = ctypes.c_int(0)
    _LIBPETSC.PetscOptionsUsed(None, name.encode(), ctypes.byref(flag))
    return bool(flag.value)
