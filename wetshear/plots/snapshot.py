"""A picture of the cell at one instant (``wetshear show RUN_DIR --render``, ``make figures``),
drawn headless with matplotlib (Agg) from a :class:`wetshear.measure.snapshot.FrameView`:

(a) the grains cut by the mid-plane x3 = L3/2 (circles of the section radius), coloured by
    their peculiar velocity along the flow, dv1 / (gamma_dot L2): a shear band shows as a
    layer of one colour between layers of the other;
(b) the force network of the pairs whose midpoint lies in a slab three grains thick around
    x3 = L3/2, projected on the 1-2 plane: line width proportional to the normal force,
    repulsive (contacts) dark red, attractive (capillary bridges pulling) blue;
(c) the profile of the mean peculiar velocity along 1 across the gradient direction 2.

Pairs that cross the cell boundary are drawn from both grains (clipped at the cell).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wetshear.plots.style import plt, write_figure

REPULSIVE, ATTRACTIVE = "#8b0000", "#1f5fbf"
SLAB_HALF_WIDTH = 1.5  # mean diameters: the slab of the force network is 3 grains thick


def snapshot_figure(view, title: str = "", shear_rate: float | None = None):
    """The three-panel figure of ``view`` (a ``FrameView``); returns the matplotlib figure.
    ``shear_rate`` (gamma_dot) scales the velocities (default: the frame's own)."""
    from matplotlib.collections import EllipseCollection, LineCollection

    L1, L2, L3 = (float(x) for x in view.box)
    gd = shear_rate if shear_rate is not None else view.shear_rate
    scale = abs(gd) * L2 if gd and np.isfinite(gd) else 1.0
    x, d = view.positions, view.diameters
    dv1 = view.peculiar_velocities[:, 0] / scale
    width = 3.2 * L1 / L2
    fig, axes = plt.subplots(1, 3, figsize=(2 * width + 2.6, 3.6),
                             gridspec_kw={"width_ratios": [width, width, 1.6]},
                             layout="constrained")
    # (a) grains cut by the mid-plane
    ax = axes[0]
    dz = x[:, 2] - 0.5 * L3
    cut = np.abs(dz) < 0.5 * d
    section = 2.0 * np.sqrt(np.maximum((0.5 * d[cut]) ** 2 - dz[cut] ** 2, 0.0))
    vmax = float(np.percentile(np.abs(dv1), 98)) if len(dv1) else 1.0
    vmax = vmax if vmax > 0 else 1.0
    circles = EllipseCollection(section, section, np.zeros(cut.sum()), units="xy",
                                offsets=x[cut, :2], offset_transform=ax.transData,
                                cmap="RdBu_r", edgecolors="0.3", linewidths=0.2)
    circles.set_array(dv1[cut])
    circles.set_clim(-vmax, vmax)
    ax.add_collection(circles)
    bar = fig.colorbar(circles, ax=ax, shrink=0.8, pad=0.01)
    bar.set_label(r"$\delta v_1/(\dot\gamma L_2)$" if scale != 1.0 else r"$\delta v_1$")
    ax.set_title(f"(a) grains at $x_3 = L_3/2$ ({int(cut.sum())} of {len(d)})", fontsize=8)
    # (b) force network
    ax = axes[1]
    half = min(SLAB_HALF_WIDTH * float(np.mean(d)) if len(d) else 1.0, 0.5 * L3)
    if len(view.pair_i):
        xi = x[view.pair_i]
        mid = xi + 0.5 * view.branch
        slab = np.abs(mid[:, 2] % L3 - 0.5 * L3) < half
        f = view.normal_force[slab]
        start = xi[slab, :2]
        end = start + view.branch[slab, :2]
        xj = x[view.pair_j[slab], :2]
        # a pair crossing the boundary: the other half from grain j's side
        crossing = np.any(np.abs(end - xj) > 1e-6, axis=1)
        segments = np.concatenate([np.stack([start, end], 1),
                                   np.stack([xj[crossing], xj[crossing]
                                             - view.branch[slab][crossing, :2]], 1)])
        force = np.concatenate([f, f[crossing]])
        mean = float(np.mean(np.abs(force))) if len(force) else 1.0
        lw = np.clip(0.8 * np.abs(force) / (mean if mean > 0 else 1.0), 0.1, 3.0)
        pulls = force < 0  # drawn first, under the repulsive network
        for sel, colour, alpha in ((pulls, ATTRACTIVE, 0.6), (~pulls, REPULSIVE, 0.9)):
            ax.add_collection(LineCollection(segments[sel], linewidths=lw[sel], colors=colour,
                                             alpha=alpha, capstyle="round"))
        ax.plot([], [], color=REPULSIVE, label=f"repulsive ({int(np.sum(f >= 0))})")
        ax.plot([], [], color=ATTRACTIVE, label=f"attractive ({int(np.sum(f < 0))})")
        ax.legend(loc="upper right", fontsize=6, frameon=True, framealpha=0.8)
    ax.set_title(rf"(b) normal forces, $|x_3 - L_3/2| < {half:.3g}$", fontsize=8)
    for ax in axes[:2]:
        ax.add_patch(plt.Rectangle((0, 0), L1, L2, fill=False, lw=0.6, color="0.2"))
        ax.set_xlim(0, L1)
        ax.set_ylim(0, L2)
        ax.set_aspect("equal")
        ax.set_xlabel(r"$x_1$ (flow)")
        ax.set_ylabel(r"$x_2$ (gradient)")
    # (c) profile of the peculiar velocity
    ax = axes[2]
    nbins = max(4, min(20, int(L2 / 1.0)))
    edges = np.linspace(0, L2, nbins + 1)
    which = np.clip(np.digitize(x[:, 1], edges) - 1, 0, nbins - 1)
    counts = np.bincount(which, minlength=nbins)
    prof = np.bincount(which, weights=dv1, minlength=nbins) / np.maximum(counts, 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    ax.plot(prof, centres, "o-", ms=2.5, lw=0.8, color="C0")
    ax.axvline(0.0, color="0.5", lw=0.5)
    ax.set_ylim(0, L2)
    ax.set_xlabel(r"$\langle\delta v_1\rangle/(\dot\gamma L_2)$" if scale != 1.0
                  else r"$\langle\delta v_1\rangle$")
    ax.set_title("(c) profile", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=8)
    return fig


def write_snapshot(view, path: Path, title: str = "", dpi: int = 150) -> Path:
    """Draw :func:`snapshot_figure` and write it to ``path`` (PNG, atomically)."""
    fig = snapshot_figure(view, title)
    try:
        return write_figure(fig, Path(path), dpi=dpi)
    finally:
        plt.close(fig)
