"""A :class:`~wetshear.measure.configuration.Configuration` in the standard trajectory
formats that particle viewers open without plugins: GSD (HOOMD-blue's schema; OVITO,
freud, VMD's gsd plugin, ParaView through OVITO or gsd's Python reader) and extended XYZ
(OVITO, ASE, VMD).

One frame of GSD (``gsd.hoomd.Frame``; N grains, M pairs)::

    configuration/step        time steps since initialization
    configuration/box         (Lx, Ly, Lz, xy, 0, 0) = (L1, L2, L3, Delta/L2, 0, 0): the
                              Lees–Edwards cell as the triclinic box it is at that instant
                              (:func:`wetshear.space.lees_edwards.triclinic_tilt`), so that
                              viewers wrap and replicate it correctly
    particles/position        (N, 3) float32, centred box (HOOMD: fractional coordinates
                              in [-1/2, 1/2)); grain order = grain id
    particles/velocity        (N, 3) velocity in the centre-of-mass frame (v - <v>_m)
    particles/diameter, mass  (N,)
    particles/types           ["grain"] (typeid 0)
    log/particles/peculiar_velocity   (N, 3) velocity relative to the mean flow, in the
                              centre-of-mass frame (Configuration.peculiar_velocities, T1.15)
    log/particles/angular_velocity    (N, 3) rad per time unit (only where the engine gives it)
    log/particles/force       (N, 3) sum of the pair forces on the grain (contact, capillary,
                              lubrication; not the one-body drag of a suspension)
    log/particles/contact_count, bridge_count   (N,) int32
    bonds/types               ["contact", "bridge", "lubrication"]: a pair in contact
                              (gap < 0, wet or dry), a distant capillary bridge (no
                              contact), a pair near enough to carry a lubrication force
    bonds/group               (M, 2) grain ids (i, j); bonds/typeid (M,)
    log/bonds/normal_force    (M,) total normal force along n_ij = r_ij/|r_ij|, > 0 repulsive
    log/bonds/elastic_normal_force, capillary_force, gap   (M,)
    log/bonds/tangential_force        (M, 3)
    log/bonds/bridge          (M,) uint8: the pair holds a capillary bridge
    log/particles/film_volume, log/bonds/bridge_volume   (N,), (M,) liquid volumes (a^3),
                              under liquid migration only (SPEC §1.11)
    log/wetshear/strain, time, shear_rate, image_shift, dilation_rate   (1,) float64
    log/wetshear/box          (3,) float64: (L1, L2, L3) unrounded

Floats are single precision (GSD's HOOMD schema), except the ``log/wetshear`` scalars.
Units: the engine's reduced units (dem: a = m = P = 1; suspension: a = eta0 = P = 1).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from wetshear.measure.configuration import Configuration
from wetshear.space.lees_edwards import from_triclinic, to_triclinic, triclinic_tilt

GRAIN_TYPES = ("grain",)
PAIR_TYPES = ("contact", "bridge", "lubrication")
CONTACT, BRIDGE, LUBRICATION = range(3)
F32 = np.float32


def hoomd_box(box, image_shift: float) -> np.ndarray:
    """(6,) HOOMD box ``(Lx, Ly, Lz, xy, xz, yz)`` of a cell of edges ``box`` (3,) whose
    upper image is shifted by ``image_shift`` along 1."""
    L1, L2, L3 = (float(x) for x in box)
    return np.array([L1, L2, L3, triclinic_tilt(L1, L2, float(image_shift)), 0.0, 0.0])


def pair_types(config: Configuration) -> tuple[np.ndarray, np.ndarray]:
    """The pairs a frame keeps and their bond type: (indices into ``config.pairs``, (K,)
    typeid). Kept: contacts, bridges, and near pairs that carry a force (lubrication)."""
    p = config.pairs
    carries = np.any(np.asarray(p.force) != 0.0, axis=1) if len(p.i) else np.zeros(0, bool)
    keep = np.flatnonzero(p.contact | p.bridge | carries)
    typeid = np.where(p.contact[keep], CONTACT,
                      np.where(p.bridge[keep], BRIDGE, LUBRICATION)).astype(np.uint32)
    return keep, typeid


def grain_fields(config: Configuration) -> dict[str, np.ndarray]:
    """Per-grain fields of a frame, float64 (the frame stores them in float32):
    ``velocity`` (centre-of-mass frame), ``peculiar_velocity``, ``force`` (N, 3) and
    ``contact_count``, ``bridge_count`` (N,) int32; ``angular_velocity`` (N, 3) when the
    configuration has it."""
    N = len(config.diameters)
    v = np.asarray(config.velocities, float)
    m = np.asarray(config.masses, float)
    p = config.pairs
    i, j = np.asarray(p.i, np.int64), np.asarray(p.j, np.int64)
    pf = np.asarray(p.force, float).reshape(-1, 3)
    # pair force = force exerted by i on j: +F on j, -F on i (bincount: a fixed-order sum)
    force = np.stack([np.bincount(j, pf[:, a], minlength=N) - np.bincount(i, pf[:, a], minlength=N)
                      for a in range(3)], axis=1)
    contact, bridge = np.asarray(p.contact, bool), np.asarray(p.bridge, bool)
    out = {
        "velocity": v - (m[:, None] * v).sum(axis=0) / m.sum() if N else v,
        "peculiar_velocity": config.peculiar_velocities(),
        "force": force,
        "contact_count": (np.bincount(i[contact], minlength=N)
                          + np.bincount(j[contact], minlength=N)).astype(np.int32),
        "bridge_count": (np.bincount(i[bridge], minlength=N)
                         + np.bincount(j[bridge], minlength=N)).astype(np.int32),
    }
    if config.angular_velocities is not None:
        out["angular_velocity"] = np.asarray(config.angular_velocities, float)
    if getattr(config, "film_volumes", None) is not None:  # liquid migration (SPEC §1.11)
        out["film_volume"] = np.asarray(config.film_volumes, float)
    return out


def gsd_frame(config: Configuration, step: int):
    """One ``gsd.hoomd.Frame`` of ``config`` (the layout of the module docstring)."""
    import gsd.hoomd

    L1, L2, L3 = (float(x) for x in config.box)
    shift = float(config.image_shift)
    N = len(config.diameters)
    f = gsd.hoomd.Frame()
    f.configuration.step = int(step)
    f.configuration.dimensions = 3
    f.configuration.box = hoomd_box(config.box, shift)
    f.particles.N = N
    f.particles.types = list(GRAIN_TYPES)
    f.particles.typeid = np.zeros(N, np.uint32)
    f.particles.position = to_triclinic(np.asarray(config.positions, float), L1, L2, L3,
                                        shift).astype(F32)
    f.particles.diameter = np.asarray(config.diameters, F32)
    f.particles.mass = np.asarray(config.masses, F32)
    fields = grain_fields(config)
    f.particles.velocity = fields.pop("velocity").astype(F32)
    for name, value in fields.items():
        f.log[f"particles/{name}"] = value if value.dtype == np.int32 else value.astype(F32)
    keep, typeid = pair_types(config)
    p = config.pairs
    n = np.asarray(p.normal)[keep] if len(keep) else np.zeros((0, 3))
    f.bonds.N = len(keep)
    f.bonds.types = list(PAIR_TYPES)
    f.bonds.typeid = typeid
    f.bonds.group = np.stack([np.asarray(p.i)[keep], np.asarray(p.j)[keep]], axis=1).astype(np.uint32)
    f.log["bonds/normal_force"] = np.sum(np.asarray(p.force)[keep] * n, axis=1).astype(F32)
    f.log["bonds/elastic_normal_force"] = np.asarray(p.force_normal_elastic)[keep].astype(F32)
    f.log["bonds/capillary_force"] = np.asarray(p.force_capillary)[keep].astype(F32)
    f.log["bonds/tangential_force"] = np.asarray(p.force_tangential)[keep].reshape(-1, 3).astype(F32)
    f.log["bonds/gap"] = np.asarray(p.gap)[keep].astype(F32)
    f.log["bonds/bridge"] = np.asarray(p.bridge)[keep].astype(np.uint8)
    if getattr(p, "bridge_volume", None) is not None:  # liquid migration (SPEC §1.11)
        f.log["bonds/bridge_volume"] = np.asarray(p.bridge_volume)[keep].astype(F32)
    for name, value in (("strain", config.strain), ("time", config.time),
                        ("shear_rate", config.shear_rate), ("image_shift", shift),
                        ("dilation_rate", config.dilation_rate)):
        f.log[f"wetshear/{name}"] = np.array([float(value)])
    f.log["wetshear/box"] = np.array([L1, L2, L3])
    return f


@dataclass
class FrameView:
    """A GSD frame read back in wetshear's coordinates (what the pictures draw).

    Attributes
    ----------
    positions : (N, 3) float64
        In the cell [0, L1) x [0, L2) x [0, L3).
    diameters : (N,)
    peculiar_velocities : (N, 3)
    box : (3,)  (L1, L2, L3)
    image_shift, strain, time, shear_rate : float
    pair_i, pair_j : (M,) int64
    pair_type : (M,) int64, index into :data:`PAIR_TYPES`
    normal_force : (M,) float64, > 0 repulsive
    branch : (M, 3) nearest-image r_j - r_i
    step : int
    """

    positions: np.ndarray
    diameters: np.ndarray
    peculiar_velocities: np.ndarray
    box: np.ndarray
    image_shift: float
    strain: float
    time: float
    shear_rate: float
    pair_i: np.ndarray
    pair_j: np.ndarray
    pair_type: np.ndarray
    normal_force: np.ndarray
    branch: np.ndarray
    step: int


def _log_scalar(frame, name: str, default: float = float("nan")) -> float:
    value = frame.log.get(f"wetshear/{name}")
    return float(np.asarray(value).ravel()[0]) if value is not None else default


def view_of_frame(frame) -> FrameView:
    """:class:`FrameView` of a ``gsd.hoomd.Frame`` written by :func:`gsd_frame` (or any
    HOOMD frame: the cell is taken from its box, the peculiar velocity is then the velocity)."""
    from wetshear.space.lees_edwards import nearest_image_real

    Lx, Ly, Lz, xy = (float(x) for x in np.asarray(frame.configuration.box)[:4])
    box = np.asarray(frame.log.get("wetshear/box", (Lx, Ly, Lz)), float)
    shift = _log_scalar(frame, "image_shift", xy * Ly)
    pos = from_triclinic(np.asarray(frame.particles.position, float), box[0], box[1], box[2],
                         shift)
    vel = frame.log.get("particles/peculiar_velocity", frame.particles.velocity)
    group = np.asarray(frame.bonds.group, np.int64).reshape(-1, 2)
    i, j = group[:, 0], group[:, 1]
    d = pos[j] - pos[i]
    dx, dy, dz = nearest_image_real(d[:, 0].copy(), d[:, 1].copy(), d[:, 2].copy(),
                                    box[0], box[1], box[2], shift)
    fn = frame.log.get("bonds/normal_force")
    return FrameView(positions=pos, diameters=np.asarray(frame.particles.diameter, float),
                     peculiar_velocities=np.asarray(vel, float), box=box, image_shift=shift,
                     strain=_log_scalar(frame, "strain"), time=_log_scalar(frame, "time"),
                     shear_rate=_log_scalar(frame, "shear_rate"),
                     pair_i=i, pair_j=j, pair_type=np.asarray(frame.bonds.typeid, np.int64),
                     normal_force=np.zeros(len(i)) if fn is None else np.asarray(fn, float),
                     branch=np.stack([dx, dy, dz], axis=1) if len(i) else np.zeros((0, 3)),
                     step=int(frame.configuration.step))


# -- extended XYZ -------------------------------------------------------------------------
_XYZ_FIELDS = (("peculiar_velocity", "R", 3), ("angular_velocity", "R", 3), ("force", "R", 3),
               ("contact_count", "I", 1), ("bridge_count", "I", 1))


def extxyz_frame(frame) -> str:
    """One frame of extended XYZ (the text OVITO, ASE and VMD read) of a GSD frame: the
    lattice of the triclinic box from the origin, positions of the same grains in it (the
    centred box translated by (a1 + a2 + a3)/2), ``velo``, ``radius`` and the per-grain
    ``log/particles`` fields; strain, time and step in the comment line. No pairs (the
    format has none: use GSD for the force network)."""
    Lx, Ly, Lz, xy, xz, yz = (float(x) for x in np.asarray(frame.configuration.box))
    a1, a2, a3 = np.array([Lx, 0, 0]), np.array([xy * Ly, Ly, 0]), np.array([xz * Lz, yz * Lz, Lz])
    N = int(frame.particles.N)
    cols = [np.asarray(frame.particles.position, float) + 0.5 * (a1 + a2 + a3),
            np.asarray(frame.particles.velocity, float),
            0.5 * np.asarray(frame.particles.diameter, float)[:, None]]
    props = ["species:S:1", "pos:R:3", "velo:R:3", "radius:R:1"]
    fmt = ["%.8g"] * 7
    for name, kind, width in _XYZ_FIELDS:
        value = frame.log.get(f"particles/{name}")
        if value is None:
            continue
        cols.append(np.asarray(value, float).reshape(N, width))
        props.append(f"{name}:{kind}:{width}")
        fmt += ["%d" if kind == "I" else "%.8g"] * width
    lattice = " ".join(f"{x:.9g}" for x in np.concatenate([a1, a2, a3]))
    comment = (f'Lattice="{lattice}" Properties={":".join(props)} pbc="T T T" '
               f"step={int(frame.configuration.step)} strain={_log_scalar(frame, 'strain'):.17g} "
               f"time={_log_scalar(frame, 'time'):.17g}")
    buf = io.StringIO()
    buf.write(f"{N}\n{comment}\n")
    if N:  # one row per grain, its type first
        np.savetxt(buf, np.concatenate(cols, axis=1), fmt="G " + " ".join(fmt))
    return buf.getvalue()
