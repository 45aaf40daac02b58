#!/usr/bin/env python3
"""Run LF-DEM and the wetshear suspension engine back to back on the same configuration.

LF-DEM (github.com/ryseto/LF_DEM) is built OUTSIDE this project (see
../shared/bench/lfdem/README.md: fetch the repository, ``build.sh SRC BUILD``); pass the
binary with ``--lfdem``. The script

1. generates a bidisperse (1:1.4, equal volume fractions) packing with LF-DEM's generator,
2. runs LF-DEM rate-controlled (``-r 1h``, frictionless, squeeze lubrication, cutoff 0.1 mean
   diameters, kn = 1e4 F0/a1, one-body drag, parameter file ``--lfdem-params``) on one core,
3. converts the same configuration (LF-DEM: radius of the small grain = 1, gradient = z;
   here: small diameter = 1, gradient = x2) and runs the suspension engine in rate control
   with the matching stiffness ``kappa = 3 pi 1e4`` at ``Vi = gamma_dot = 1``, g_min = 5e-5
   (LF-DEM regularises 1/(xi + 1e-4) with xi = gap / mean radius),
4. prints both: s/step (wall and CPU), steps and wall time per unit strain, eta_r over the
   window (mean and a blocking error bar for ours).

Differences that remain (quantify them with long windows): LF-DEM has 6 dof per grain
(rotations decouple exactly for normal-only lubrication), regularises 1/(xi + delta)
instead of the tangent line, and sets dt by a maximal displacement (disp_max) instead of
x_obj; contact dashpots equal the lubrication at contact in both.

Friction (``--mu`` > 0; issue 26): LF-DEM runs ``friction_model = 1`` (Coulomb, mu_static =
mu_dynamic = mu on the elastic normal force), ``kt = tangential_stiffness * kn`` and
``contact_relaxation_time_tan = -1h`` (with lubrication on, LF-DEM refuses a positive
tangential relaxation time: its tangential contact dashpot is the Jeffrey–Onishi
Y^A/Y^B/Y^C log lubrication at contact, coefficient ln(1/lub_reduce_parameter), on every
contact, sticking or sliding), lubrication still ``normal`` (squeeze only between
non-touching grains). Ours: ``mu``, the same K_T / K_N, ``tangential_lubrication: false``
and ``contact_relaxation`` (``--contact-relaxation``; default ``lfdem``) chosen so that our
point dashpot K_T tau_c equals LF-DEM's translational at-contact coefficient
``6 pi eta0 a_i g2_YA(a_j/a_i) ln(1/delta)``, averaged over the pair types of the packing
(random-mixing weights). Remaining differences: ours has no dashpot on a sliding contact
and uses spring + dashpot in the stick/slip test (LF-DEM: spring only); our dashpot is a
point dashpot at the mid-gap point, LF-DEM's the JO resistance (with its own rotational
couplings); LF-DEM's kn and kt scale with the pair's mean radius, ours are constant;
LF-DEM projects the tangential spring onto the new tangent plane, ours rotates it
objectively. The largest one (issue 26, N = 500, strain 0.75-1.5): inside an overlap LF-DEM's
normal dashpot stays at the contact value 1/delta (contact_relaxation_time = -1h), ours
continues the lubrication's tangent line and grows with the overlap, so our contacts carry
the normal load in the dashpot, the elastic F_N (the Coulomb limit) stays ~10x smaller, ~80 %
of the contacts slide and eta_r comes out 2-4x below LF-DEM's
(scripts/diag_suspension_friction_lfdem.py shows the strain series of both).
The like-for-like frictional case is ``--lubrication tangential --contact-lubrication held
--g-min 1e-4``: the complete Jeffrey–Onishi terms in both, overlaps holding the
lubrication of g = 0, whose value 2/g_min is then LF-DEM's 1/delta; there the two codes
agree (docs/validation.md, session 14: eta_r within 0.6 and 1.7 combined standard errors at
Phi = 0.50 and 0.55, the same contact numbers and overlaps).

Both codes' window means of the structure are printed after the timing table (ours: the
sample columns in ``STRUCTURE``; LF-DEM: its viscosity split and contact numbers,
:func:`lfdem_structure`).
"""

from __future__ import annotations

import argparse
import glob
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def lfdem_generate(binary: str, work: Path, N: int, phi: float, seed: int) -> Path:
    answers = f"{N}\n3\n{phi}\n1\n1\nb\n1.4\n0.5\n-1\n"
    subprocess.run(["taskset", "-c", "0", binary, "-g", "-a", str(seed)], input=answers, text=True,
                   cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    files = sorted(glob.glob(str(work / f"D3N{N}VF*Bidi1.4_0.5Cubic_{seed}_.dat")), key=os.path.getmtime)
    return Path(files[-1])


def read_lfdem_config(path: Path):
    """LF-DEM text configuration -> (positions (N,3), diameters (N,), box (3,)) in our units."""
    with open(path) as fh:
        fh.readline()
        head = fh.readline().lstrip("#").split()
    lx, ly, lz = (float(v) for v in head[3:6])
    data = np.loadtxt(path, comments="#")
    # LF-DEM: x flow, y vorticity, z gradient, lengths in small radii
    pos = np.column_stack([data[:, 0], data[:, 2], data[:, 1]]) / 2.0
    diam = data[:, 3]  # radius in a1 units = diameter in our units
    box = np.array([lx, lz, ly]) / 2.0
    return np.ascontiguousarray(pos), diam, box


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


LFDEM_DELTA = 1e-4  # lub_reduce_parameter of the parameter file
LFDEM_KN = 1e4  # kn of the parameter file, units F0 / a1


def _g2_ya(lam: float) -> float:
    """Jeffrey–Onishi g2 of X^A -> Y^A (LF-DEM's func_g2_YA)."""
    return 4 * lam * (2 + lam + 2 * lam * lam) / (15 * (1 + lam) ** 3)


def lfdem_tangential_dashpot(diam: np.ndarray, delta: float = LFDEM_DELTA) -> dict:
    """LF-DEM's at-contact tangential dashpot on the relative velocity (Y^A_11 coefficient,
    ``tangential_coeff = ln(1/delta)``) in our units (eta0 = 1, small diameter = 1), per pair
    type, and its mean with random-mixing weights (ContactDashpot.cpp)."""
    sizes = np.unique(np.round(diam, 9))
    frac = np.array([np.mean(np.isclose(diam, d)) for d in sizes])
    out, mean = {}, 0.0
    for i, di in enumerate(sizes):
        for j, dj in enumerate(sizes):
            if j < i:
                continue
            a0 = di / 2
            coeff = 6 * np.pi * a0 * _g2_ya(dj / di) * np.log(1 / delta)
            w = frac[i] * frac[j] * (1 if i == j else 2)
            out[f"{di:g}-{dj:g}"] = coeff
            mean += w * coeff
    out["mean"] = mean
    return out


def lfdem_params_text(base: str, time_end: float, mu: float, kt_ratio: float,
                      lubrication: str = "normal") -> str:
    """The LF-DEM parameter file: ``base`` with time_end and ``lubrication_model`` set and,
    for mu > 0, Coulomb friction (friction_model 1, mu_static = mu, mu_dynamic = mu,
    kt = kt_ratio * kn, tangential contact dashpot = tangential lubrication at contact)."""
    over = {"time_end": f"{time_end}h", "lubrication_model": lubrication}
    if mu > 0:
        over.update({"friction_model": "1", "mu_static": f"{mu}", "mu_dynamic": f"{mu}",
                     "kt": f"{kt_ratio * LFDEM_KN:g}h", "contact_relaxation_time_tan": "-1h"})
    lines, seen = [], set()
    for ln in base.splitlines():
        key = ln.split("=")[0].strip()
        if "=" in ln and key in over:
            lines.append(f"{key} = {over[key]};")
            seen.add(key)
        else:
            lines.append(ln)
    lines += [f"{k} = {v};" for k, v in over.items() if k not in seen]
    return "\n".join(lines) + "\n"


def _blocking_err(x) -> float:
    try:
        from wetshear.statistics.blocking import blocking

        return float(blocking(np.asarray(x, dtype=float)).err)
    except Exception:  # the statistics module is optional here
        return float(np.std(x) / np.sqrt(max(len(x), 1)))


def run_lfdem(binary: str, work: Path, conf: Path, params_file: Path, skip: float, window: float,
              mu: float = 0.0, kt_ratio: float = 0.5, lubrication: str = "normal"):
    (work / "params.txt").write_text(lfdem_params_text(params_file.read_text(), skip + window, mu,
                                                       kt_ratio, lubrication))
    for f in glob.glob(str(work / "data_*params_rate1h_shear.dat")):
        os.remove(f)
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run(["taskset", "-c", "0", binary, "-f", "-r", "1h", conf.name, "params.txt"],
                   cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True,
                   env=dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"))
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    data = np.loadtxt(glob.glob(str(work / "data_*params_rate1h_shear.dat"))[0], comments="#")
    strain, eta, dt = data[:, 1], data[:, 3], data[:, 22]
    # steps: each output interval holds (interval / mean dt) steps (as bench.sh counts them)
    steps_total = float(np.sum(np.diff(strain, prepend=0.0) / np.where(dt > 0, dt, np.inf)))
    sel = strain >= skip - 1e-9
    s = strain[sel]
    steps_window = float(np.sum(np.diff(s) / dt[sel][1:])) if s.size > 1 else float("nan")
    return {"seconds": wall, "cpu_seconds": cpu, "steps": steps_total,
            "seconds_per_step": wall / steps_total, "cpu_seconds_per_step": cpu / steps_total,
            "steps_per_unit_strain": steps_window / (s[-1] - s[0]) if s.size > 1 else steps_total / (skip + window),
            "eta_r": float(np.mean(eta[sel])), "eta_r_sd": float(np.std(eta[sel])),
            "eta_r_err": _blocking_err(eta[sel]), "strain": float(strain[-1]),
            "structure": lfdem_structure(data[sel])}


def lfdem_structure(rows: np.ndarray) -> dict:
    """Window means of LF-DEM's stress split and contact numbers (its data_ columns 4-7, 18,
    19: viscosity total / contact springs / contact dashpots / hydrodynamic, contacts and
    frictional contacts per grain), named as our sample columns."""
    eta = rows[:, 3]
    return {"sigma12_contact_share": float(np.mean(rows[:, 4] / eta)),
            "sigma12_dashpot_share": float(np.mean(rows[:, 5] / eta)),
            "sigma12_lubrication_share": float(np.mean(rows[:, 6] / eta)),
            "z_c": float(np.mean(rows[:, 17])), "z_frictional": float(np.mean(rows[:, 18]))}


#: sample columns of ours averaged over the window for the structure table
STRUCTURE = ("sigma12_contact_share", "sigma12_friction_share", "sigma12_lubrication_share",
             "z_c", "sliding_fraction", "max_overlap")


def run_ours(pos, diam, box, skip: float, window: float, every: float = 0.01, g_min: float = 5e-5,
             mu: float = 0.0, kt_ratio: float = 0.5, contact_relaxation: float = 1e-3,
             lubrication: str = "normal", contact_lubrication: str = "tangent_line"):
    from wetshear.suspension.engine import SuspensionSimulation, make_state
    from wetshear.suspension.params import SuspensionParams

    N = pos.shape[0]
    model = {}
    if mu > 0:
        model.update(mu=mu, tangential_stiffness=kt_ratio, contact_relaxation=contact_relaxation)
    if lubrication == "tangential":
        model.update(tangential_lubrication=True, lubrication_model="jeffrey_onishi")
    if contact_lubrication != "tangent_line":
        model.update(contact_lubrication=contact_lubrication)
    p = SuspensionParams(N=N, Vi=1.0, control="rate", kappa=3 * np.pi * 1e4, g_min=g_min,
                         Phi=float(np.pi * np.sum(diam**3) / 6 / np.prod(box)),
                         polydispersity={"size_ratio": 1.4}, **model)
    sim = SuspensionSimulation(p)
    sim.initialize(0, start=make_state(pos, diam, box))
    sim.advance_steps(2)  # compile / first factorization outside the timing
    for k in sim.timers:
        sim.timers[k] = 0.0
    c0, t0 = time.process_time(), time.perf_counter()
    n0, s0 = sim.steps, sim.strain
    etas, rows, n_skip, s_skip = [], [], None, None
    target = every
    while sim.strain < skip + window:
        sim.advance_to(target)
        if sim.strain >= skip:
            if n_skip is None:
                n_skip, s_skip = sim.steps, sim.strain
            row = sim.sample()
            etas.append(row["eta_r"])
            rows.append([row.get(k, float("nan")) for k in STRUCTURE])
        target += every
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = sim.steps - n0
    err = _blocking_err(etas)
    return {"seconds": wall, "cpu_seconds": cpu, "steps": steps, "seconds_per_step": wall / steps,
            "cpu_seconds_per_step": cpu / steps,
            "steps_per_unit_strain": (sim.steps - n_skip) / (sim.strain - s_skip) if sim.strain > s_skip else steps / (sim.strain - s0),
            "eta_r": float(np.mean(etas)), "eta_r_err": err, "eta_r_series": [float(e) for e in etas],
            "structure": dict(zip(STRUCTURE, (float(v) for v in np.nanmean(np.array(rows), axis=0)), strict=True)),
            "split_ms": {k: 1e3 * v / steps for k, v in sim.timers.items()},
            "cg_iterations_per_solve": sim._solver.counts["iterations"] / max(sim._solver.counts["solves"], 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lfdem", required=True, help="LF_DEM binary (built outside this project)")
    from wetshear.peers import peer_path

    default_params = peer_path("lfdem", "params_frictionless_normal_lub.txt")
    ap.add_argument("--lfdem-params", default=str(default_params))
    ap.add_argument("--N", type=int, default=500)
    ap.add_argument("--phi", type=float, default=0.55)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--skip", type=float, default=0.0, help="strain before the measuring window")
    ap.add_argument("--window", type=float, default=0.1, help="measured strain window")
    ap.add_argument("--workdir", default=None)
    ap.add_argument("--skip-lfdem", action="store_true", help="only run ours on LF-DEM's packing")
    ap.add_argument("--g-min", type=float, default=5e-5,
                    help="our regularisation gap / mean diameter (5e-5: same delta as LF-DEM's "
                         "1/(xi + 1e-4); 1e-4: same resistance at contact)")
    ap.add_argument("--config", default=None, help="an existing LF-DEM configuration (skips generation)")
    ap.add_argument("--mu", type=float, default=0.0,
                    help="Coulomb friction in both codes (0: the frictionless comparison)")
    ap.add_argument("--tangential-stiffness", type=float, default=0.5, help="K_T / K_N (kt / kn) in both")
    ap.add_argument("--contact-relaxation", default="lfdem",
                    help="ours, strain units, with --mu > 0: a number, or lfdem = K_T tau_c equal "
                         "to LF-DEM's mean at-contact tangential dashpot")
    ap.add_argument("--lubrication", choices=["normal", "tangential"], default="normal",
                    help="normal: squeeze only in both (LF-DEM lubrication_model normal; ours "
                         "tangential_lubrication false); tangential: the complete Jeffrey-Onishi "
                         "log terms in both (LF-DEM tangential; ours tangential_lubrication true, "
                         "lubrication_model jeffrey_onishi), the like-for-like frictional case: "
                         "both codes' at-contact tangential resistance is then the lubrication's, "
                         "and --contact-relaxation defaults to 1e-6 (our extra dashpot negligible)")
    ap.add_argument("--contact-lubrication", choices=["tangent_line", "held"], default="tangent_line",
                    help="ours, general case: lubrication inside overlaps continued along the "
                         "tangent line (SPEC) or held at its g = 0 value (as LF-DEM's contacts)")
    ap.add_argument("--only", choices=["both", "ours", "lfdem"], default="both")
    ap.add_argument("--json", default=None, help="also write the results to this file")
    a = ap.parse_args(argv)
    work = Path(a.workdir or f"/tmp/lfdem_vs_wetshear_{a.N}_{a.phi}")
    work.mkdir(parents=True, exist_ok=True)
    binary = str(Path(a.lfdem).resolve())
    if a.config:
        conf = work / Path(a.config).name
        if not conf.exists():
            conf.write_bytes(Path(a.config).read_bytes())
    else:
        conf = lfdem_generate(binary, work, a.N, a.phi, a.seed)
    pos, diam, box = read_lfdem_config(conf)
    print(f"configuration {conf.name}: N = {pos.shape[0]}, Phi = {np.pi * np.sum(diam**3) / 6 / np.prod(box):.4f}, "
          f"strain window {a.skip}..{a.skip + a.window}", flush=True)
    c_rel = 1e-3
    if a.mu > 0:
        dp = lfdem_tangential_dashpot(diam)
        k_t = a.tangential_stiffness * 3 * np.pi * LFDEM_KN
        if a.contact_relaxation != "lfdem":
            c_rel = float(a.contact_relaxation)
        else:
            c_rel = 1e-6 if a.lubrication == "tangential" else dp["mean"] / k_t
        print(f"friction mu = {a.mu}, K_T/K_N = {a.tangential_stiffness}; LF-DEM at-contact tangential "
              f"dashpot {', '.join(f'{k}: {v:.2f}' for k, v in dp.items())}; ours K_T tau_c = "
              f"{k_t * c_rel:.2f} (contact_relaxation = {c_rel:.3e})", flush=True)
    run_lf = not a.skip_lfdem and a.only != "ours"
    ours = None if a.only == "lfdem" else run_ours(pos, diam, box, a.skip, a.window, g_min=a.g_min, mu=a.mu,
                                                    kt_ratio=a.tangential_stiffness, contact_relaxation=c_rel,
                                                    lubrication=a.lubrication,
                                                    contact_lubrication=a.contact_lubrication)
    lf = run_lfdem(binary, work, conf, Path(a.lfdem_params), a.skip, a.window, mu=a.mu,
                   kt_ratio=a.tangential_stiffness, lubrication=a.lubrication) if run_lf else None
    rows = ([("wetshear", ours)] if ours else []) + ([("LF-DEM", lf)] if lf else [])
    print(f"{'code':10s} {'ms/step':>9s} {'cpu ms/step':>12s} {'steps/strain':>13s} {'s/strain':>9s} "
          f"{'cpu s/strain':>13s} {'eta_r':>14s}")
    for name, r in rows:
        err = r.get("eta_r_err", r.get("eta_r_sd", float("nan")))
        print(f"{name:10s} {1e3 * r['seconds_per_step']:9.2f} {1e3 * r['cpu_seconds_per_step']:12.2f} "
              f"{r['steps_per_unit_strain']:13.0f} {r['seconds_per_step'] * r['steps_per_unit_strain']:9.1f} "
              f"{r['cpu_seconds_per_step'] * r['steps_per_unit_strain']:13.1f} "
              f"{r['eta_r']:8.2f} ± {err:4.2f}")
    keys = sorted({k for _, r in rows for k in r.get("structure", {})})
    print("window means: " + ", ".join(keys))
    for name, r in rows:
        st = r.get("structure", {})
        print(f"{name:10s} " + " ".join(f"{st.get(k, float('nan')):8.3f}" for k in keys))
    if a.json:
        import json

        Path(a.json).write_text(json.dumps({"N": int(pos.shape[0]), "phi": a.phi, "mu": a.mu,
                                            "lubrication": a.lubrication,
                                            "contact_lubrication": a.contact_lubrication,
                                            "skip": a.skip, "window": a.window,
                                            "contact_relaxation": c_rel, "wetshear": ours,
                                            "lfdem": lf}, indent=1, default=float))
    if ours:
        print("wetshear split (ms/step):", {k: round(v, 2) for k, v in ours["split_ms"].items()},
              f"CG iterations/solve {ours['cg_iterations_per_solve']:.1f}")
    if lf and ours:
        print(f"speed-up per step (wall) {lf['seconds_per_step'] / ours['seconds_per_step']:.1f}x, "
              f"(cpu) {lf['cpu_seconds_per_step'] / ours['cpu_seconds_per_step']:.1f}x; "
              f"per unit strain {lf['seconds_per_step'] * lf['steps_per_unit_strain'] / (ours['seconds_per_step'] * ours['steps_per_unit_strain']):.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
