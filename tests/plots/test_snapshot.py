"""The picture of the cell (``wetshear show --render``): what each panel draws."""

from __future__ import annotations

import numpy as np

from wetshear.measure.snapshot import gsd_frame, view_of_frame
from wetshear.plots.snapshot import ATTRACTIVE, REPULSIVE, SLAB_HALF_WIDTH, snapshot_figure
from wetshear.plots.style import plt

from ..measure.test_snapshot import hand_made


def test_panels_draw_the_cut_grains_and_the_slab_of_pairs_with_their_sign():
    config = hand_made(2.7, seed=3)
    view = view_of_frame(gsd_frame(config, step=1))
    fig = snapshot_figure(view, "title")
    try:
        grains, network, profile = fig.axes[:3]
        (circles,) = grains.collections
        cut = np.abs(config.positions[:, 2] - 3.0) < 0.5
        assert len(circles.get_offsets()) == cut.sum() > 10
        # colour = peculiar velocity along 1 over gamma_dot L2
        np.testing.assert_allclose(circles.get_array(),
                                   config.peculiar_velocities()[cut, 0] / (0.1 * 5.0), rtol=1e-5)
        pulls, pushes = network.collections
        mid = (view.positions[view.pair_i] + 0.5 * view.branch)[:, 2] % 6.0
        slab = np.abs(mid - 3.0) < SLAB_HALF_WIDTH
        f = view.normal_force[slab]
        end = view.positions[view.pair_i][slab, :2] + view.branch[slab, :2]
        crossing = np.any(np.abs(end - view.positions[view.pair_j][slab, :2]) > 1e-6, axis=1)
        assert crossing.sum() > 0  # pairs across the boundary are drawn from both grains
        assert len(pushes.get_segments()) == np.sum(f >= 0) + np.sum(crossing & (f >= 0))
        assert len(pulls.get_segments()) == np.sum(f < 0) + np.sum(crossing & (f < 0)) > 0
        assert tuple(pushes.get_colors()[0][:3]) == tuple(int(REPULSIVE[k:k + 2], 16) / 255
                                                          for k in (1, 3, 5))
        assert tuple(pulls.get_colors()[0][:3]) == tuple(int(ATTRACTIVE[k:k + 2], 16) / 255
                                                         for k in (1, 3, 5))
        assert len(profile.lines[0].get_xdata()) >= 4
    finally:
        plt.close(fig)
