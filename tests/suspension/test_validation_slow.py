"""Slow validation against the peer code LF-DEM (../shared/bench/lfdem/README.md)."""

import numpy as np
import pytest

from wetshear.statistics.blocking import blocking
from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams


@pytest.mark.slow
def test_relative_viscosity_matches_lfdem_at_phi_055():
    # LF-DEM, N = 500 bidisperse 1:1.4, Phi = 0.55, rate control, kn = 1e4 F0/a1, window
    # strain 1-2: eta_r = 11.5 +- 1 (README). Same model here: kappa = 3 pi 1e4 at Vi = 1,
    # regularisation scale g_min = 5e-5 mean diameters (LF-DEM's 1e-4 mean radii).
    p = SuspensionParams(N=500, Vi=1.0, control="rate", Phi=0.55, kappa=3 * np.pi * 1e4,
                         g_min=5e-5, polydispersity={"size_ratio": 1.4})
    sim = SuspensionSimulation(p)
    sim.initialize(1)
    sim.advance_to(1.0)
    etas = []
    for k in range(1, 101):
        sim.advance_to(1.0 + 0.01 * k)
        etas.append(sim.sample()["eta_r"])
    res = blocking(np.array(etas))
    assert abs(res.mean - 11.5) < 2.0 * np.hypot(1.0, res.err)


def _frictional_window(params, start, strain, n=100, seed=1):
    """Shear ``strain`` from ``start`` (a fresh packing when None), sampling n times; means
    and blocking error bars of mu*, Phi, and the largest antisymmetric-stress residual."""
    sim = SuspensionSimulation(params)
    sim.initialize(seed, start=start)
    s0 = sim.strain
    rows = []
    while sim.strain < s0 + strain:
        sim.advance_to(sim.strain + strain / n)
        rows.append(sim.sample())
    out = {c: blocking(np.array([r[c] for r in rows])) for c in ("mu", "Phi")}
    if params.rotations:
        out["asym"] = max(r["sigma_antisymmetric"] for r in rows)
        out["sliding"] = float(np.nanmean([r["sliding_fraction"] for r in rows]))
    return out, sim.state()


@pytest.mark.slow
def test_friction_raises_mu_and_lowers_phi_and_keeps_the_stress_symmetric():
    # SPEC §2.7: friction lowers the jamming fraction and raises the friction coefficient
    # of a suspension (Mari et al. 2014); N = 200, Vi = 0.05, strain 1 to settle, 1 measured
    base = dict(N=200, Vi=0.05)
    plain_start = _frictional_window(SuspensionParams(**base), None, 1.0, n=10)[1]
    plain, _ = _frictional_window(SuspensionParams(**base), plain_start, 1.0)
    fric_p = SuspensionParams(**base, mu=0.5, tangential_lubrication=True)
    fric_start = _frictional_window(fric_p, None, 1.0, n=10)[1]
    fric, _ = _frictional_window(fric_p, fric_start, 1.0)
    print("frictionless", plain, "\nfrictional", fric)
    assert fric["mu"].mean - plain["mu"].mean > 3 * np.hypot(fric["mu"].err, plain["mu"].err)
    assert plain["Phi"].mean - fric["Phi"].mean > 3 * np.hypot(fric["Phi"].err, plain["Phi"].err)
    # the torque balance holds to the solver's tolerance (CG rtol = 1e-4 in the energy norm),
    # so the antisymmetric stress vanishes to ~1e-4 P (1.06e-4 measured here)
    assert fric["asym"] < 10 * fric_p.solver.rtol and 0.0 < fric["sliding"] < 1.0


@pytest.mark.slow
def test_contact_relaxation_time_does_not_move_the_frictional_rheology():
    # the tangential contact dashpot (K_T tau_c, tau_c = contact_relaxation / gamma_dot) is a
    # numerical device (SPEC §2.7): halving tau_c from one steady start must leave mu*, Phi
    # within two combined error bars (95 %: the windows decorrelate, as in test_dt_rule)
    base = dict(N=200, Vi=0.05, mu=0.5, tangential_lubrication=True)
    start = _frictional_window(SuspensionParams(**base), None, 1.0, n=10)[1]
    a, _ = _frictional_window(SuspensionParams(**base), start, 1.0)
    b, _ = _frictional_window(SuspensionParams(**base, contact_relaxation=5e-4), start, 1.0)
    print("tau_c 1e-3", a, "\ntau_c 5e-4", b)
    for c in ("mu", "Phi"):
        assert abs(a[c].mean - b[c].mean) < 2 * np.hypot(a[c].err, b[c].err), c
