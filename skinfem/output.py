"""Run outputs: history.csv (one row per converged step, flushed as it goes), fields.xdmf (P1 time series for
ParaView), the force-depth plot, and a copy of the resolved scene.

Units in every file: mm, N, MPa, s (column names carry them)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import dolfinx
import numpy as np
from mpi4py import MPI

from .report import figure


class OutputError(RuntimeError):
    """An output folder that cannot take the run (exists with files, not writable, a file): one line, every rank."""


def prepare(out: Path, comm: MPI.Comm, overwrite: bool = False) -> None:
    """Make ``out`` ready for a new run before anything is computed: created if missing; an existing folder that
    holds files is refused unless ``overwrite`` (then emptied); the folder must take a file. Rank 0 checks, every
    rank raises the same :class:`OutputError`."""
    message = ""
    if comm.rank == 0:
        try:
            message = _prepare(out, overwrite)
        except OSError as err:
            message = f"output folder {str(out)!r}: {err.strerror or err}"
    message = comm.bcast(message, root=0)
    if message:
        raise OutputError(message)


def _prepare(out: Path, overwrite: bool) -> str:
    import shutil

    name = repr(str(out))
    for parent in [out, *out.parents]:
        if parent.exists() and not parent.is_dir():
            return f"output folder {name}: {str(parent)!r} is a file, not a folder"
    if out.exists():
        held = sorted(p.name for p in out.iterdir())
        if held and not overwrite:
            shown = ", ".join(held[:4]) + (", ..." if len(held) > 4 else "")
            return (f"output folder {name} already holds {len(held)} entries ({shown}): choose a new folder, or "
                    "pass --overwrite to empty it first")
        for p in out.iterdir():
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    probe = out / ".skinfem-write-test"
    probe.write_bytes(b"0" * 4096)
    probe.unlink()
    return ""


class History:
    """CSV history written by rank 0; each row flushed, so a run that stops early leaves a readable file.
    ``rows``: the rows a resumed run keeps (written first)."""

    def __init__(self, path: Path, columns: list[str], comm: MPI.Comm, rows: list[dict] | None = None):
        self.columns, self.rank = columns, comm.rank
        self.rows: list[dict] = []
        if self.rank == 0:
            self._f = open(path, "w", newline="")
            self._w = csv.DictWriter(self._f, fieldnames=columns)
            self._w.writeheader()
            self._f.flush()
        for row in rows or []:
            self.append(row)

    def append(self, row: dict) -> None:
        self.rows.append(row)
        if self.rank == 0:
            self._w.writerow({k: (f"{v:.12g}" if isinstance(v, float) else v) for k, v in row.items()})
            self._f.flush()

    def close(self) -> None:
        if self.rank == 0:
            self._f.close()


def _quiet_hdf5() -> None:
    """Turn off the HDF5 library's printing of its error stack (a failed write is reported once, by skinfem)."""
    import ctypes

    try:
        with open("/proc/self/maps") as f:
            libs = sorted({line.split()[-1] for line in f if "libhdf5" in line and ".so" in line
                           and "hl" not in line.rsplit("/", 1)[-1]})
        for lib in libs:
            ctypes.CDLL(lib).H5Eset_auto2(ctypes.c_int64(0), None, None)  # H5E_DEFAULT
    except (OSError, AttributeError):
        pass  # the stack is then printed: noisy, not wrong


#: One output's files in a run's ``fields/``: ``step_<n>.xdmf`` and its ``.h5`` (n from 1, six digits).
STEP_PREFIX = "step_"
_STEP_FILE = re.compile(rf"{STEP_PREFIX}(\d+)\.")


def step_path(folder: Path, n: int) -> Path:
    """The XDMF file of output number ``n`` in ``folder`` (its mesh and fields in the ``.h5`` beside it)."""
    return folder / f"{STEP_PREFIX}{n:06d}.xdmf"


def drop_outputs_after(folder: Path, start: int) -> None:
    """Delete the files of ``folder`` (a run's ``fields/``) of outputs after number ``start``: those a resumed run
    writes again, with whatever a killed write left beside them (``step_000008.h5.locktest``). Other files stay."""
    for path in folder.glob(f"{STEP_PREFIX}*"):
        m = _STEP_FILE.match(path.name)
        if m and int(m.group(1)) > start:
            path.unlink(missing_ok=True)


class Fields:
    """Fields for ParaView: displacement (mm, P1), von Mises stress (MPa, per cell), layer index, contact pressure
    (MPa), and (with cracks) the damage of the crack faces, (with a consumed core) its eroded cells.

    Each output time is written to its own file, ``fields/step_<n>.xdmf`` (+ ``.h5``), closed at once, so that a
    run killed at any moment leaves every finished output readable; ``fields.xdmf`` (rewritten by a rename after
    each output) gathers them into one time series. ``start``: the number of outputs a resumed run keeps."""

    def __init__(self, path: Path, problem, start: int = 0):
        msh = problem.model.mesh
        self.msh, self.comm = msh, msh.comm
        self.master, self.folder = path, path.with_suffix("")
        _quiet_hdf5()
        if self.comm.rank == 0:
            self.folder.mkdir(exist_ok=True)
            drop_outputs_after(self.folder, start)
        self.comm.barrier()
        self.count = start
        self._mesh_grid: str | None = None  # the mesh's grid, as the master's text
        self._series: dict[str, list[str]] = {}  # each field's grids over time, as the master's text
        if self.comm.rank == 0:
            for n in range(1, start + 1):
                self._gather(n)
        gdim = msh.geometry.dim
        P1v = dolfinx.fem.functionspace(msh, ("Lagrange", 1, (gdim,)))
        DG0 = dolfinx.fem.functionspace(msh, ("DG", 0))
        self.u1 = dolfinx.fem.Function(P1v, name="displacement_mm")
        self.vm = dolfinx.fem.Function(DG0, name="von_mises_MPa")
        self.layer = dolfinx.fem.Function(DG0, name="layer")
        self.pressure = dolfinx.fem.Function(dolfinx.fem.functionspace(msh, ("Lagrange", 1)),
                                             name="contact_pressure_MPa")
        ct = problem.model.cell_tags
        self.layer.x.array[ct.indices] = (ct.values // 10 - 1).astype(float)
        self.layer.x.scatter_forward()
        self.pressure_expr = dolfinx.fem.Expression(problem.contact.pressure(problem.kin.position(problem.u)),
                                                    self.pressure.function_space.element.interpolation_points())
        self.cracks = problem.cracks
        self.damage = dolfinx.fem.Function(self.pressure.function_space, name="crack_damage")
        self._crack_d = [dolfinx.fem.Function(c.Q) for c in self.cracks]
        self._crack_p1 = dolfinx.fem.Function(self.pressure.function_space)
        self.erosion = problem.erosion
        self.eroded = dolfinx.fem.Function(DG0, name="eroded") if self.erosion is not None else None

    def write(self, t: float, u, vm_cells: np.ndarray) -> None:
        """Write the fields at time t (s); ``u`` is the problem's displacement."""
        self.u1.interpolate(u)
        self.vm.x.array[: vm_cells.size] = vm_cells
        self.vm.x.scatter_forward()
        self.pressure.interpolate(self.pressure_expr)
        self.damage.x.array[:] = 0.0
        for c, d in zip(self.cracks, self._crack_d):  # damage on the crack faces, 0 elsewhere
            d.x.array[:] = 0.0
            d.x.array[c.nodes] = c.damage()
            self._crack_p1.interpolate(d)
            np.maximum(self.damage.x.array, self._crack_p1.x.array, out=self.damage.x.array)
        if self.eroded is not None:  # 1 on the consumed core's eroded cells
            self.eroded.x.array[:] = 1.0 - self.erosion.alive.x.array
        extra = ((self.damage,) if self.cracks else ()) + ((self.eroded,) if self.eroded is not None else ())
        if self.erosion is not None and self.erosion.average is not None:  # the nonlocal criterion's W / W_c (-)
            extra += (self.erosion.average.field,)
        n = self.count + 1
        with dolfinx.io.XDMFFile(self.comm, str(step_path(self.folder, n)), "w") as xdmf:
            xdmf.write_mesh(self.msh)
            for f in (self.u1, self.vm, self.layer, self.pressure) + extra:
                xdmf.write_function(f, t)
        self.count = n
        if self.comm.rank == 0:
            self._gather(n)
            self._write_master()

    def _gather(self, n: int) -> None:
        """Add output n's grids to the time series (rank 0), their data paths made relative to fields.xdmf. Each
        grid is kept as the text it has in the master, so that writing the master serialises one output's grids,
        not every output's again (the series grows with the run)."""
        import xml.etree.ElementTree as ET

        ET.register_namespace("xi", XINCLUDE)
        root = ET.parse(step_path(self.folder, n)).getroot()
        prefix = self.folder.name + "/"
        for item in root.iter("DataItem"):
            item.text = prefix + (item.text or "").strip()
        domain = root.find("Domain")
        assert domain is not None, f"{step_path(self.folder, n)} holds no Domain"
        for grid in domain.findall("Grid"):
            if grid.get("GridType") == "Uniform" and self._mesh_grid is None:
                self._mesh_grid = _grid_text(grid, 2)
            elif grid.get("GridType") == "Collection":
                self._series.setdefault(str(grid.get("Name")), []).extend(_grid_text(g, 3)
                                                                          for g in grid.findall("Grid"))

    def _write_master(self) -> None:
        from xml.sax.saxutils import quoteattr

        assert self._mesh_grid is not None, "no output gathered"
        lines = ['<?xml version="1.0"?>', '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>',
                 f'<Xdmf xmlns:xi="{XINCLUDE}" Version="3.0">', "  <Domain>", self._mesh_grid]
        for name, grids in self._series.items():
            lines.append(f'    <Grid Name={quoteattr(name)} GridType="Collection" CollectionType="Temporal">')
            lines.extend(grids)
            lines.append("    </Grid>")
        lines += ["  </Domain>", "</Xdmf>", ""]
        tmp = self.master.with_name(".fields.xdmf.tmp")
        tmp.write_text("\n".join(lines))
        tmp.replace(self.master)

    def close(self) -> None:
        pass


#: The XInclude namespace of dolfinx's XDMF files.
XINCLUDE = "https://www.w3.org/2001/XInclude"


def _grid_text(grid, level: int) -> str:
    """An XDMF grid element as text indented to ``level`` (two spaces a level), without the XInclude namespace's
    declaration, which the master's root holds."""
    import xml.etree.ElementTree as ET

    ET.indent(grid, space="  ", level=level)
    grid.tail = None
    text = ET.tostring(grid, encoding="unicode").replace(f' xmlns:xi="{XINCLUDE}"', "", 1)
    return "  " * level + text


def force_depth_plot(rows: list[dict], path: Path, title: str) -> None:
    with figure(path, title, size=(5, 3.6)) as ax:
        ax.plot([r["needle_depth_mm"] * 1e3 for r in rows], [r["reaction_force_N"] * 1e3 for r in rows], "o-", ms=3)
        ax.set_xlabel("needle tip depth below the undeformed surface (um)")
        ax.set_ylabel("reaction force on the needle (mN)")


def depth_time_plot(rows: list[dict], path: Path, title: str, epidermis_mm: float, marks: dict[str, float]) -> None:
    """Tip depth and crack extent against time (um, s), with reference times ``marks`` (label: s) drawn."""
    t = [r["time_s"] for r in rows]
    with figure(path, title) as ax:
        for key, label in (("needle_depth_mm", "needle tip"), ("crack_through_mm", "crack from the surface"),
                           ("crack_damaged_depth_mm", "deepest damage")):
            ax.plot(t, [r[key] * 1e3 for r in rows], label=label)
        ax.axhline(epidermis_mm * 1e3, color="0.5", ls=":", lw=1, label="epidermis/dermis")
        for label, x in marks.items():
            ax.axvline(x, color="C3", ls="--", lw=1)
            ax.text(x, ax.get_ylim()[1], label, color="C3", fontsize=7, rotation=90, va="top", ha="right")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("depth below the undeformed surface (um)")


def energy_plot(rows: list[dict], path: Path, title: str) -> None:
    """The energy audit against time (mJ): external work, its parts, and the residual (numerical dissipation, and
    with a Prony series the viscous work)."""
    t = [r["time_s"] for r in rows]
    with figure(path, title) as ax:
        for key in ("external_work_mJ", "elastic_energy_mJ", "contact_energy_mJ", "cohesive_stored_mJ",
                    "cohesive_dissipation_mJ", "eroded_energy_mJ", "friction_dissipation_mJ", "kinetic_energy_mJ",
                    "damping_dissipation_mJ", "relaxed_kinetic_mJ", "energy_residual_mJ"):
            vals = [r[key] for r in rows]
            if any(vals):
                ax.plot(t, vals, label=key.removesuffix("_mJ").replace("_", " "),
                        ls="--" if key == "energy_residual_mJ" else "-")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("energy (mJ)")
