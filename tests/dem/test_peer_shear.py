"""Peer cross-check (slow): the dry pressure-controlled shear of ``shared/bench/lammps``
(README: N = 4000, mu = 0.3, kappa = 8400, zeta = 0.98, I = 0.1, dt = 5e-4, skin 0.2 a).

LAMMPS (``in.shear_pc``, after strain 5, averaged over strain 5): mu* = -<P_xy>/<P_yy>
= 0.418-0.423, Phi = 0.5764-0.5766, <P_yy> = 0.994-1.004, z_c ~ 3.

wetshear starts from the peer's steady state (``steady_vc_phi0.5766.data.gz``), shears
strain 1 to forget the volume-controlled start and the missing contact history, then
averages over strain 5. Error bars: Flyvbjerg–Petersen blocking of the sampled series.
Expected differences: the Coulomb cone on N_e instead of |N_e + N_v| (and, with
``normal_clamp = false``, no tension clamp; see ``test_peer_contact.py``) make contacts slide
a little earlier (smaller effective friction when approaching) — a few percent in mu* at
most at I = 0.1; the run prints the measured difference so that it can be quoted.

Measured with the default normal clamp and the SIMD contact batches (session 5, 1 thread,
104 s on the idle machine): mu* = 0.4236 +- 0.0018 (LAMMPS 0.4205 +- 0.0025: +0.7 %, within
the combined error bar), Phi = 0.57596 +- 0.00036 (LAMMPS 0.5765: -0.00054, 1.5 error bars),
<sigma_22> = 1.0001 +- 0.0008, z_c = 3.15. Before the clamp became the default (unclamped):
mu* = 0.4247 +- 0.0034, Phi = 0.5754 +- 0.0004 (-0.0011, 2.5 error bars: without the
tension clamp viscous tension holds separating pairs together, see
``test_unclamped_viscous_tension_keeps_the_pair_together``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetshear.bench.dem import peer_state_path
from wetshear.statistics.blocking import blocking

LAMMPS_MU = (0.418, 0.423)
LAMMPS_PHI = (0.5764, 0.5766)
LAMMPS_MU_SPREAD = 0.5 * (LAMMPS_MU[1] - LAMMPS_MU[0])


@pytest.mark.slow
@pytest.mark.skipif(peer_state_path() is None, reason="peer start state (shared/bench/lammps) missing")
@pytest.mark.parametrize("schedule", ["blocks", "tiles"])  # the two pair-loop schedules
def test_dry_pressure_controlled_shear_agrees_with_lammps(schedule):
    from wetshear.bench.dem import make_simulation

    sim, origin = make_simulation(4000, threads=1, control="pressure", start="lammps",
                                  schedule=schedule)
    assert origin == "lammps"
    steps_per_strain = int(round(1.0 / (sim.dt * sim.shear_rate)))
    sim.advance_steps(steps_per_strain)  # transient: strain 1
    every = 20
    s12, s22, phi, zc = [], [], [], []
    for _ in range(5 * steps_per_strain // every):
        sim.advance_steps(every)
        row = sim.sample()
        s12.append(row["sigma_12"])
        s22.append(row["sigma_22"])
        phi.append(row["Phi"])
        zc.append(row["z_c"])
    s12, s22, phi = np.array(s12), np.array(s22), np.array(phi)
    b12, b22, bphi = blocking(np.abs(s12)), blocking(s22), blocking(phi)
    mu_ratio = b12.mean / b22.mean  # LAMMPS' definition -<P_xy>/<P_yy>
    mu_err = mu_ratio * math.hypot(b12.err / b12.mean, b22.err / b22.mean)
    mu_avg = blocking(np.abs(s12) / s22)  # SPEC's <|sigma_12|/sigma_22>
    mu_l = 0.5 * sum(LAMMPS_MU)
    phi_l = 0.5 * sum(LAMMPS_PHI)
    print(f"\nwetshear: mu* = -<s12>/<s22> = {mu_ratio:.4f} +- {mu_err:.4f} "
          f"(<|s12|/s22> = {mu_avg.mean:.4f} +- {mu_avg.err:.4f}), "
          f"Phi = {bphi.mean:.5f} +- {bphi.err:.5f}, <s22> = {b22.mean:.4f} +- {b22.err:.4f}, "
          f"z_c = {np.mean(zc):.2f}")
    print(f"LAMMPS  : mu* = {mu_l:.4f} +- {LAMMPS_MU_SPREAD:.4f}, Phi = {phi_l:.5f}")
    print(f"difference wetshear - LAMMPS: mu* {mu_ratio - mu_l:+.4f} "
          f"({(mu_ratio - mu_l) / mu_l:+.1%}), Phi {bphi.mean - phi_l:+.5f}")
    # stress control holds the normal stress (SPEC §1.4)
    assert b22.mean == pytest.approx(1.0, abs=max(0.01, 3 * b22.err))
    # agreement: within 3 combined standard errors, widened by the documented
    # Coulomb/clamp difference (<= 3% of mu* at I = 0.1)
    sigma = math.hypot(mu_err, LAMMPS_MU_SPREAD)
    assert abs(mu_ratio - mu_l) <= 3 * sigma + 0.03 * mu_l
    assert abs(bphi.mean - phi_l) <= 3 * math.hypot(bphi.err, 1e-4) + 0.002
