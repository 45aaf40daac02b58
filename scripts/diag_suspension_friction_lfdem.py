#!/usr/bin/env python3
"""Strain series of the suspension engine with friction on an LF-DEM packing (issue 26
diagnostics for scripts/bench_suspension_vs_lfdem.py --mu): eta_r, contact share of
sigma_12, friction share, z_c (contacts per grain, = LF-DEM's "contact number"), sliding
fraction, max overlap, every --every strain; LF-DEM's columns of the same strains from its
data file when given (--lfdem-data).

    python scripts/diag_suspension_friction_lfdem.py CONF.dat --mu 0.5 --strain 1.5 \
        [--lfdem-data WORK/data_..._shear.dat] [--contact-relaxation 3.382e-4]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_suspension_vs_lfdem import LFDEM_KN, lfdem_tangential_dashpot, read_lfdem_config  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config")
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--tangential-stiffness", type=float, default=0.5)
    ap.add_argument("--contact-relaxation", default="lfdem")
    ap.add_argument("--tangential-lubrication", action="store_true")
    ap.add_argument("--g-min", type=float, default=5e-5)
    ap.add_argument("--strain", type=float, default=1.5)
    ap.add_argument("--every", type=float, default=0.05)
    ap.add_argument("--lfdem-data", default=None)
    a = ap.parse_args(argv)
    from wetshear.suspension.engine import SuspensionSimulation, make_state
    from wetshear.suspension.params import SuspensionParams

    pos, diam, box = read_lfdem_config(Path(a.config))
    k_t = a.tangential_stiffness * 3 * np.pi * LFDEM_KN
    c_rel = (lfdem_tangential_dashpot(diam)["mean"] / k_t if a.contact_relaxation == "lfdem"
             else float(a.contact_relaxation))
    extra = {"mu": a.mu, "tangential_stiffness": a.tangential_stiffness, "contact_relaxation": c_rel,
             "tangential_lubrication": a.tangential_lubrication} if a.mu > 0 else \
        {"tangential_lubrication": a.tangential_lubrication}
    p = SuspensionParams(N=pos.shape[0], Vi=1.0, control="rate", kappa=3 * np.pi * LFDEM_KN, g_min=a.g_min,
                         Phi=float(np.pi * np.sum(diam**3) / 6 / np.prod(box)),
                         polydispersity={"size_ratio": 1.4}, **extra)
    lf = None
    if a.lfdem_data:
        lf = np.loadtxt(a.lfdem_data, comments="#")
    sim = SuspensionSimulation(p)
    sim.initialize(0, start=make_state(pos, diam, box))
    print(f"mu = {a.mu}, contact_relaxation = {c_rel:.3e}, tangential_lubrication = {a.tangential_lubrication}")
    print("strain  eta_r  contact_share friction_share  z_c  sliding  max_overlap  steps | LF-DEM: eta_r eta_contact z_c")
    t0 = time.process_time()
    target = a.every
    while sim.strain < a.strain - 1e-9:
        sim.advance_to(target)
        s = sim.sample()
        line = (f"{sim.strain:6.3f} {s['eta_r']:6.2f} {s['sigma12_contact_share']:8.3f} "
                f"{s.get('sigma12_friction_share', float('nan')):8.3f} {s['z_c']:6.3f} "
                f"{s.get('sliding_fraction', float('nan')):6.3f} {s['max_overlap']:9.2e} {sim.steps:7d}")
        if lf is not None:
            k = int(np.argmin(np.abs(lf[:, 1] - sim.strain)))
            line += f" | {lf[k, 3]:6.2f} {lf[k, 4]:6.2f} {lf[k, 17]:6.3f}"
        print(line, flush=True)
        target += a.every
    print(f"cpu {time.process_time() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
