"""Normal-force and gap distributions on fixed bins (SPEC §1.8).

Every pdf is ``counts / (M * bin width)`` over the M bonds of its set, so that
``sum(pdf * width)`` is the fraction of the set inside the bin range (out-of-range values
are counted in M but not binned). Fixed edges make samples and runs comparable.

Sets: contacts (gap < 0) and distant bridges; forces are the net normal force F.n
(> 0 repulsive). Dry runs (F0 = 0) give NaN for the pdfs normalized by F0.
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.coordination import bond_normal_force

EDGES = {
    # contacts: F^N / <F^N_c>
    "force_pdf_c_mean": np.linspace(-2.0, 8.0, 101),
    # contacts: F^N / F0
    "force_pdf_c_F0": np.linspace(-2.0, 18.0, 101),
    # distant bridges: F^N / F0 (between -1 and 0 for Maugis)
    "force_pdf_d_F0": np.linspace(-1.1, 0.1, 61),
    # distant bridges: F^N / <F^N_d> (positive: both negative)
    "force_pdf_d_mean": np.linspace(0.0, 4.0, 81),
    # contacts: log10(h/a), deflection h = -gap
    "deflection_pdf": np.linspace(-7.0, -1.0, 61),
    # all listed pairs with gap >= 0: g/a
    "gap_pdf": np.linspace(0.0, 0.3, 61),
}


#: coordinate (dimension) name of each pdf's bin centres.
COORD_NAMES = {"force_pdf_c_mean": "Fc_over_mean", "force_pdf_c_F0": "Fc_over_F0",
               "force_pdf_d_F0": "Fd_over_F0", "force_pdf_d_mean": "Fd_over_mean",
               "deflection_pdf": "log10_h_over_a", "gap_pdf": "g_over_a"}


def pdf(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(len(edges) - 1,) density normalized by the number of values (NaN if none)."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return np.full(len(edges) - 1, np.nan)
    counts, _ = np.histogram(values, bins=edges)
    return counts / (len(values) * np.diff(edges))


def centres(name: str) -> np.ndarray:
    e = EDGES[name]
    return 0.5 * (e[1:] + e[:-1])


def distributions(config) -> dict[str, np.ndarray]:
    """All pdfs of :data:`EDGES` for one configuration; each (len(edges) - 1,)."""
    p = config.pairs
    a = float(np.mean(config.diameters))
    F0 = float(config.parameters.get("F0", 0.0) or 0.0)
    contact = np.asarray(p.contact, bool)
    distant = np.asarray(p.bridge, bool) & ~contact
    fn = bond_normal_force(p)
    gap = np.asarray(p.gap, float)
    fc, fd = fn[contact], fn[distant]
    out = {}
    out["force_pdf_c_mean"] = pdf(fc / np.mean(fc), EDGES["force_pdf_c_mean"]) \
        if len(fc) and np.mean(fc) != 0 else np.full(100, np.nan)
    nan = {k: np.full(len(e) - 1, np.nan) for k, e in EDGES.items()}
    out["force_pdf_c_F0"] = pdf(fc / F0, EDGES["force_pdf_c_F0"]) if F0 > 0 else nan["force_pdf_c_F0"]
    out["force_pdf_d_F0"] = pdf(fd / F0, EDGES["force_pdf_d_F0"]) if F0 > 0 else nan["force_pdf_d_F0"]
    out["force_pdf_d_mean"] = pdf(fd / np.mean(fd), EDGES["force_pdf_d_mean"]) \
        if len(fd) and np.mean(fd) != 0 else nan["force_pdf_d_mean"]
    h = -gap[contact] / a
    with np.errstate(divide="ignore"):
        out["deflection_pdf"] = pdf(np.log10(h[h > 0]) if len(h) else h, EDGES["deflection_pdf"])
    out["gap_pdf"] = pdf(gap[gap >= 0] / a, EDGES["gap_pdf"])
    return out
