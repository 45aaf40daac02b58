"""Validation against SPEC §3: a reduced dry campaign (mu = 0.3 and frictionless mu = 0),
fitted with mu*(I) = mu0 + c I^alpha and 1/Phi = 1/Phi0 + e I^nu, compared with

* mu = 0.3 (kappa = 8400, zeta = 0.98): mu0* ~ 0.33-0.34, Phi0 ~ 0.60;
* mu = 0 (rigid limit, Peyneau & Roux 2008): mu0* ~ 0.10, Phi0 ~ 0.64 (approached slowly
  as I -> 0, so a fit over moderate I may sit above 0.10 / below 0.64).

The campaign file is written to ``<out>/validate_dry.yaml`` (kept, so the runs are resumed
and extended when the script is re-run with a larger ``--strain``). Prints the fitted
table, the comparison, N, strains and the CPU time of the runs (from their status files).

Usage::

    python scripts/validate_dry.py [--N 1000] [--strain 30] [--I 0.005 0.01 0.02 0.05 0.1 0.2]
                                   [--mu 0.3 0.0] [-j 2] [--out runs/validate_dry] [--no-run]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

REFERENCE = {  # SPEC §3: mu -> (mu0* range, Phi0 range)
    0.3: ((0.33, 0.34), (0.595, 0.605)),
    0.0: ((0.095, 0.105), (0.635, 0.645)),
}


def campaign_yaml(N: int, strain: float, I: list[float], mus: list[float], out: Path) -> str:
    return f"""# written by scripts/validate_dry.py (SPEC 3 validation, dry spheres)
name: validate_dry
engine: dem
output: {out.resolve()}
base:
  N: {N}
  kappa: 8400
  zeta: 0.98
  Pstar: .inf
  capillary: {{law: none}}
grid:
  mu: {json.dumps(mus)}
  I: {json.dumps(I)}
seeds: [1]
stop: {{strain: {strain}, rel_error: 0.005, min_strain: {min(strain, 10.0)}}}
sample: {{every_strain: 0.01, microstructure_every_strain: 1.0}}
checkpoint: {{every_strain: 2.0, every_seconds: 300}}
init: {{chain: I, from: larger}}
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, default=1000)
    ap.add_argument("--strain", type=float, default=30.0)
    ap.add_argument("--I", type=float, nargs="+", default=[0.005, 0.01, 0.02, 0.05, 0.1, 0.2])
    ap.add_argument("--mu", type=float, nargs="+", default=[0.3, 0.0])
    ap.add_argument("-j", "--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "validate_dry")
    ap.add_argument("--no-run", action="store_true", help="only merge and fit what exists")
    args = ap.parse_args(argv)

    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "validate_dry.yaml"
    path.write_text(campaign_yaml(args.N, args.strain, sorted(args.I), args.mu, args.out))
    if not args.no_run:
        rc = subprocess.call([sys.executable, "-m", "wetshear.cli", "run", str(path), "-j", str(args.jobs)])
        if rc != 0:
            print(f"wetshear run exited with {rc}; fitting what exists")

    from wetshear.analysis.commands import merge_to_file
    from wetshear.analysis.fits import fit_rate_laws, format_table, pm
    from wetshear.campaign.expand import load_campaign

    campaign = load_campaign(path)
    ds, _ = merge_to_file(campaign)
    fits = fit_rate_laws(ds, "I")
    print(format_table({"rate": fits}))
    print()
    print(f"N = {args.N}, target strain {args.strain}, I = {sorted(args.I)}")
    cpu = float(ds["wall_time"].sum(skipna=True))
    strains = ds["strain"].values
    print(f"strains done: {float(strains.min()):.1f} ... {float(strains.max()):.1f}; "
          f"total run wall time {cpu:.0f} s ({cpu / 3600:.2f} h, 1 thread per run)")
    print(f"{'mu':>5} {'mu0* fit':>18} {'SPEC 3':>12} {'Phi0 fit':>20} {'SPEC 3':>14}  verdict")
    for mu in args.mu:
        sel = {"mu_param": mu} if "mu_param" in fits.dims else {}
        f = fits.sel(sel) if sel else fits
        if "Pstar" in f.dims:
            f = f.isel(Pstar=0)
        m, me = (float(f[v].sel(param="mu0")) for v in ("value", "value_err"))
        p, pe = (float(f[v].sel(param="Phi0")) for v in ("value", "value_err"))
        ref = REFERENCE.get(mu)
        if ref is None:
            print(f"{mu:>5} {pm(m, me):>18} {'-':>12} {pm(p, pe):>20} {'-':>14}")
            continue
        (m_lo, m_hi), (p_lo, p_hi) = ref

        def agrees(v, e, lo, hi):
            return lo - 2 * e <= v <= hi + 2 * e

        verdict = "agrees" if agrees(m, me, m_lo, m_hi) and agrees(p, pe, p_lo, p_hi) else "DIFFERS"
        print(f"{mu:>5} {pm(m, me):>18} {f'{m_lo}-{m_hi}':>12} {pm(p, pe):>20} {f'{p_lo}-{p_hi}':>14}  {verdict}")
    # the raw points, for the note
    print()
    for mu in args.mu:
        sub = ds.sel(mu_param=mu) if "mu_param" in ds.dims else ds
        for I in sub["I"].values:
            s = sub.sel(I=I).squeeze()
            print(f"mu={mu:<4} I={I:<7g} mu*={pm(float(s['mu']), float(s['mu_err'])):>18} "
                  f"Phi={pm(float(s['Phi']), float(s['Phi_err'])):>20} strain={float(s['strain']):.1f} "
                  f"state={s['state'].item()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
