"""Read and write LAMMPS ``atom_style sphere`` data files (the DEM peer, SPEC §1).

The peer decks of ``shared/bench/lammps`` use ``units lj`` with diameter a = 1 and density
6/pi, so mass m = 1: LAMMPS' numbers are already our reduced units (a = m = P = 1) and
are returned unchanged, except that positions are shifted to the box origin (0, 0, 0).

Geometry. A sheared LAMMPS box is triclinic with edge vectors (Lx, 0, 0), (xy, Ly, 0),
(0, 0, Lz) (xz = yz = 0 for simple shear along x with gradient along y). Its image lattice
is exactly the Lees–Edwards lattice of SPEC §1.4 with image shift Delta = xy: a grain at
(x, y, z) is the same periodic system whether x is wrapped in the tilted cell (LAMMPS) or
in the rectangle [0, Lx) (Lees–Edwards), because the two differ by whole multiples of Lx at
the same y (hence the same streaming velocity). :meth:`LammpsData.lees_edwards_positions`
returns the rectangular form. Velocities written by ``fix deform ... remap v`` include the
streaming profile v_x = gamma_dot (y - ylo), zero at the lower boundary.

File layout handled (LAMMPS ``write_data``)::

    <title line>
    N atoms / T atom types / xlo xhi / ylo yhi / zlo zhi / [xy xz yz]
    Atoms # sphere      id type diameter density x y z [ix iy iz]
    Velocities          id vx vy vz wx wy wz

gzip is used when the path ends in ``.gz`` (read and write).
"""

from __future__ import annotations

import gzip
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

GRAIN_DENSITY = 6.0 / math.pi
"""Density that makes a sphere of diameter 1 have mass 1 (reduced units, SPEC §1.1)."""

_SECTIONS = ("Atoms", "Velocities", "Masses", "Ellipsoids", "Lines", "Triangles", "Bodies",
             "Bonds", "Angles", "Dihedrals", "Impropers", "Pair Coeffs", "PairIJ Coeffs")


@dataclass
class LammpsData:
    """Contents of an ``atom_style sphere`` data file, sorted by atom id.

    Attributes (N grains; reduced units a = m = 1)
    ----------
    ids : (N,) int64            LAMMPS atom ids (ascending).
    types : (N,) int64          atom types.
    diameters : (N,) float64    diameters (a).
    masses : (N,) float64       density * pi d^3 / 6.
    positions : (N, 3) float64  centres relative to the box origin (xlo, ylo, zlo), as
                                written (inside the tilted cell for a triclinic box).
    images : (N, 3) int64       image flags (0 when the file has none).
    velocities : (N, 3) float64 translational velocities, streaming profile included.
    angular_velocities : (N, 3) float64  (wx, wy, wz), rad per time unit.
    box : (3,) float64          edges (Lx, Ly, Lz).
    origin : (3,) float64       (xlo, ylo, zlo) of the file.
    tilt : (3,) float64         (xy, xz, yz); zeros for an orthogonal box.
    timestep : int              LAMMPS step in the header (0 if absent).
    """

    ids: np.ndarray
    types: np.ndarray
    diameters: np.ndarray
    masses: np.ndarray
    positions: np.ndarray
    images: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    box: np.ndarray
    origin: np.ndarray
    tilt: np.ndarray
    timestep: int = 0

    @property
    def N(self) -> int:
        return int(self.ids.shape[0])

    @property
    def volume(self) -> float:
        return float(np.prod(self.box))

    @property
    def phi(self) -> float:
        """Solid fraction sum(pi d^3/6) / volume."""
        return float(np.pi / 6.0 * np.sum(self.diameters**3) / self.volume)

    @property
    def delta(self) -> float:
        """Lees–Edwards image shift Delta = xy wrapped into [0, Lx) (SPEC §1.4)."""
        return float(self.tilt[0] % self.box[0])

    def lees_edwards_positions(self) -> np.ndarray:
        """(N, 3) centres wrapped into the rectangle [0, Lx) x [0, Ly) x [0, Lz) of the
        Lees–Edwards cell with shift :attr:`delta` (same periodic system; x changes by whole
        multiples of Lx at fixed y, so velocities are unchanged)."""
        if np.any(self.tilt[1:] != 0.0):
            raise ValueError("only xy tilt (simple shear along x, gradient y) maps onto Lees–Edwards")
        p = self.positions.copy()
        if np.any(p[:, 1] < 0.0) or np.any(p[:, 1] >= self.box[1]):
            # crossing the gradient boundary would also shift v_x by gamma_dot Ly, which a
            # data file does not tell us: refuse rather than guess
            raise ValueError("positions outside [ylo, yhi): remap them in LAMMPS (write_data does)")
        p[:, 2] %= self.box[2]
        p[:, 0] %= self.box[0]
        for d in range(3):  # x % L may round up to L for tiny negative x
            p[p[:, d] >= self.box[d], d] = 0.0
        return p

    def unwrapped_positions(self) -> np.ndarray:
        """(N, 3) positions with the image flags applied (tilted lattice)."""
        im = self.images
        p = self.positions.copy()
        p[:, 0] += im[:, 0] * self.box[0] + im[:, 1] * self.tilt[0] + im[:, 2] * self.tilt[1]
        p[:, 1] += im[:, 1] * self.box[1] + im[:, 2] * self.tilt[2]
        p[:, 2] += im[:, 2] * self.box[2]
        return p


def _repr(x) -> str:
    return repr(float(x))


def _open_text(path: Path, mode: str):
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, mode + "b"), encoding="ascii")
    return open(path, mode, encoding="ascii")


def _section_name(line: str) -> str | None:
    head = line.split("#")[0].strip()
    for name in _SECTIONS:
        if head == name:
            return name
    return None


def read_lammps_data(path: str | Path) -> LammpsData:
    """Parse a LAMMPS ``atom_style sphere`` data file (``.gz`` allowed).

    Raises ``ValueError`` for another atom style, missing atoms or inconsistent counts.
    """
    path = Path(path)
    with _open_text(path, "r") as fh:
        lines = fh.read().splitlines()
    m = re.search(r"timestep\s*=\s*(\d+)", lines[0]) if lines else None
    timestep = int(m.group(1)) if m else 0
    n_atoms = None
    lo = np.zeros(3)
    hi = np.ones(3)
    tilt = np.zeros(3)
    sections: dict[str, list[str]] = {}
    styles: dict[str, str] = {}
    k = 1
    while k < len(lines):
        line = lines[k]
        name = _section_name(line)
        if name is None:
            words = line.split("#")[0].split()
            if len(words) >= 2 and words[-1] == "atoms":
                n_atoms = int(words[0])
            for d, axis in enumerate("xyz"):
                if len(words) == 4 and words[2:] == [f"{axis}lo", f"{axis}hi"]:
                    lo[d], hi[d] = float(words[0]), float(words[1])
            if len(words) == 6 and words[3:] == ["xy", "xz", "yz"]:
                tilt[:] = [float(w) for w in words[:3]]
            k += 1
            continue
        styles[name] = line.partition("#")[2].strip()
        # a section: a blank line, then rows until a blank line followed by a keyword or EOF
        k += 1
        while k < len(lines) and not lines[k].strip():
            k += 1
        rows = []
        while k < len(lines) and lines[k].strip() and _section_name(lines[k]) is None:
            rows.append(lines[k].split("#")[0])
            k += 1
        sections[name] = rows
    if n_atoms is None or "Atoms" not in sections:
        raise ValueError(f"{path}: not a LAMMPS data file with an 'atoms' count and an Atoms section")
    if styles.get("Atoms") not in ("", "sphere"):
        raise ValueError(f"{path}: atom style '{styles['Atoms']}' is not 'sphere'")
    atoms = np.array([r.split() for r in sections["Atoms"]], dtype=np.float64)
    if atoms.shape[0] != n_atoms:
        raise ValueError(f"{path}: header says {n_atoms} atoms, Atoms section has {atoms.shape[0]}")
    if atoms.shape[1] not in (7, 10):
        raise ValueError(f"{path}: Atoms rows have {atoms.shape[1]} columns, expected 7 or 10 "
                         "(id type diameter density x y z [ix iy iz])")
    order = np.argsort(atoms[:, 0], kind="stable")
    atoms = atoms[order]
    ids = atoms[:, 0].astype(np.int64)
    diam = atoms[:, 2].copy()
    density = atoms[:, 3]
    # LAMMPS: for diameter 0 the density column is the mass
    masses = np.where(diam > 0, density * np.pi / 6.0 * diam**3, density)
    images = atoms[:, 7:10].astype(np.int64) if atoms.shape[1] == 10 else np.zeros((n_atoms, 3), np.int64)
    vel = np.zeros((n_atoms, 3))
    omega = np.zeros((n_atoms, 3))
    if "Velocities" in sections:
        v = np.array([r.split() for r in sections["Velocities"]], dtype=np.float64)
        if v.shape != (n_atoms, 7):
            raise ValueError(f"{path}: Velocities section must have {n_atoms} rows 'id vx vy vz wx wy wz'")
        v = v[np.argsort(v[:, 0], kind="stable")]
        if not np.array_equal(v[:, 0].astype(np.int64), ids):
            raise ValueError(f"{path}: Velocities ids do not match Atoms ids")
        vel = v[:, 1:4].copy()
        omega = v[:, 4:7].copy()
    return LammpsData(ids=ids, types=atoms[:, 1].astype(np.int64), diameters=diam, masses=masses,
                      positions=atoms[:, 4:7] - lo, images=images, velocities=vel,
                      angular_velocities=omega, box=hi - lo, origin=lo.copy(), tilt=tilt,
                      timestep=timestep)


def write_lammps_data(path: str | Path, positions: np.ndarray, box: np.ndarray, *,
                      diameters: np.ndarray | None = None, velocities: np.ndarray | None = None,
                      angular_velocities: np.ndarray | None = None,
                      images: np.ndarray | None = None, xy: float = 0.0,
                      density: float = GRAIN_DENSITY, timestep: int = 0,
                      title: str = "wetshear") -> None:
    """Write an ``atom_style sphere`` data file that LAMMPS' ``read_data`` accepts.

    positions : (N, 3) centres (box origin at 0), e.g. Lees–Edwards rectangular positions;
    box : (3,) edges; xy : Lees–Edwards shift Delta written as the tilt factor (a triclinic
    box is written when ``xy != 0``; the x coordinates are then remapped into the tilted
    cell by whole multiples of Lx, which changes nothing physically). Velocities include the
    streaming profile (as LAMMPS' ``remap v`` expects). ``.gz`` paths are gzipped.
    """
    path = Path(path)
    pos = np.asarray(positions, np.float64).copy()
    n = pos.shape[0]
    box = np.asarray(box, np.float64)
    d = np.ones(n) if diameters is None else np.asarray(diameters, np.float64)
    vel = np.zeros((n, 3)) if velocities is None else np.asarray(velocities, np.float64)
    om = np.zeros((n, 3)) if angular_velocities is None else np.asarray(angular_velocities, np.float64)
    im = np.zeros((n, 3), np.int64) if images is None else np.asarray(images, np.int64)
    triclinic = xy != 0.0
    if triclinic:
        # LAMMPS requires |xy| <= Lx/2 for read_data unless box tilt large is set: use the
        # equivalent tilt in [-Lx/2, Lx/2) (the lattice is the same).
        xy = float((xy + 0.5 * box[0]) % box[0] - 0.5 * box[0])
        shear = xy * pos[:, 1] / box[1]
        pos[:, 0] = (pos[:, 0] - shear) % box[0] + shear
    f = _repr  # shortest round-tripping decimal form of each float
    out = io.StringIO()
    out.write(f"LAMMPS data file via {title}, timestep = {int(timestep)}\n\n")
    out.write(f"{n} atoms\n1 atom types\n\n")
    for k, axis in enumerate("xyz"):
        out.write(f"0 {f(box[k])} {axis}lo {axis}hi\n")
    if triclinic:
        out.write(f"{f(xy)} 0 0 xy xz yz\n")
    out.write("\nAtoms # sphere\n\n")
    for i in range(n):
        out.write(f"{i + 1} 1 {f(d[i])} {f(density)} {f(pos[i, 0])} {f(pos[i, 1])} {f(pos[i, 2])} "
                  f"{im[i, 0]} {im[i, 1]} {im[i, 2]}\n")
    out.write("\nVelocities\n\n")
    for i in range(n):
        out.write(f"{i + 1} {f(vel[i, 0])} {f(vel[i, 1])} {f(vel[i, 2])} "
                  f"{f(om[i, 0])} {f(om[i, 1])} {f(om[i, 2])}\n")
    with _open_text(path, "w") as fh:
        fh.write(out.getvalue())
