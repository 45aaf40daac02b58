"""Clusters of durably bonded grains (SPEC §1.8, T2.28).

For a minimum age tau_cl (strain units), grains are joined by every bond (contact or
bridge) whose age (:func:`wetshear.measure.ages.bond_age`) is at least
``tau_cl / gamma_dot``; clusters are the connected components of that graph
(``scipy.sparse.csgraph.connected_components``). Isolated grains are clusters of size 1.
Reported: the number of clusters per bin of log10(size) of width 1/4, bin n holding the
sizes with n/4 < log10 S <= (n + 1)/4 as the study bins them (edges :data:`LOG_SIZE_EDGES`
from -1/4, so singletons S = 1 have the first bin and S = 10, 100, 1000 close the bins
(3/4, 1], (7/4, 2], (11/4, 3]; sizes up to 10^4.75 = 56234) and the mass-averaged size
``<S>_m = sum S_i^2 / sum S_i`` (T2.28; singletons included, so <S>_m >= 1).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

TAU_CL = (0.25, 0.5, 1.0, 2.0, 5.0)
LOG_SIZE_EDGES = np.arange(-0.25, 4.75 + 1e-9, 0.25)


def cluster_sizes(n_grains: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(n_clusters,) sizes of the connected components of the graph with edges (i, j)."""
    i = np.asarray(i, np.int64)
    j = np.asarray(j, np.int64)
    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(n_grains, n_grains)).tocsr()
    _, labels = connected_components(g, directed=False)
    return np.bincount(labels)


def mass_averaged_size(sizes: np.ndarray) -> float:
    """<S>_m = sum S^2 / sum S (T2.28)."""
    s = np.asarray(sizes, float)
    return float(np.sum(s**2) / np.sum(s)) if len(s) else float("nan")


def size_histogram(sizes: np.ndarray, edges: np.ndarray = LOG_SIZE_EDGES) -> np.ndarray:
    """(len(edges) - 1,) number of clusters per bin edges[n] < log10 S <= edges[n + 1]
    (right-closed bins; sizes outside (edges[0], edges[-1]] are not counted).

    The comparison is made on S against 10^edge (exact at integer edges: 10^1 = 10.0), not
    on log10 S, so that S = 10, 100, 1000 fall in the bin that they close."""
    s = np.asarray(sizes, float)
    thresholds = 10.0 ** np.asarray(edges, float)
    k = np.searchsorted(thresholds, s, side="left") - 1  # edges[k] < log10 S <= edges[k + 1]
    nbins = len(edges) - 1
    k = k[(k >= 0) & (k < nbins)]
    return np.bincount(k, minlength=nbins).astype(float)


class Clusters:
    """Cluster statistics versus minimum bond age (freud style).

    Parameters
    ----------
    tau_cl : sequence of minimum ages in strain units (default 0.25, 0.5, 1, 2, 5).

    After :meth:`compute`: ``size_histogram`` (len(tau_cl), 20) cluster counts,
    ``mass_averaged_size`` (len(tau_cl),), ``sizes`` (list of arrays).
    """

    def __init__(self, tau_cl=TAU_CL):
        self.tau_cl = tuple(float(t) for t in tau_cl)
        self._r: dict | None = None

    def compute_graph(self, n_grains: int, i, j, age_strain) -> "Clusters":
        """Same on a plain bond list: (M,) grain indices and (M,) ages in strain units."""
        age = np.asarray(age_strain, float)
        i, j = np.asarray(i), np.asarray(j)
        sizes, hist, sm = [], [], []
        for t in self.tau_cl:
            keep = np.isfinite(age) & (age >= t)
            s = cluster_sizes(n_grains, i[keep], j[keep])
            sizes.append(s)
            hist.append(size_histogram(s))
            sm.append(mass_averaged_size(s))
        self._r = {"sizes": sizes, "size_histogram": np.array(hist),
                   "mass_averaged_size": np.array(sm)}
        return self

    def compute(self, config) -> "Clusters":
        from wetshear.measure.ages import bond_age

        p = config.pairs
        age = bond_age(p) * float(config.shear_rate)
        return self.compute_graph(len(config.diameters), p.i, p.j, age)

    @property
    def sizes(self) -> list[np.ndarray]:
        return self._r["sizes"]

    @property
    def size_histogram(self) -> np.ndarray:
        return self._r["size_histogram"]

    @property
    def mass_averaged_size(self) -> np.ndarray:
        return self._r["mass_averaged_size"]
