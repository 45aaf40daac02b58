# The frictional suspension campaign (campaigns/frictional_suspension.yaml, issue 26, SPEC 2.7)
# cut down to N = 500, Vi >= 1e-3 and 3 strain units per run: Coulomb friction mu = 0.5 with
# tangential pair lubrication, stiff contacts (kappa = 1e5), pressure imposed (J = Vi, to be
# compared with the law of Boyer, Guazzelli & Pouliquen 2011 in the figure
# frictional_rheology), each Vi chained from the final state at the next larger one. It shows
# the trend of mu*(J) and Phi(J) towards the frictional critical state, not converged values.
# Cost (issue 26's target was under 45 minutes on 2 cores; not met): measured on this
# project's 2-core VM with two runs sharing it, steps per unit strain 2.95e3 (Vi = 0.1),
# 5.2e3 (0.05), ~2e4 (0.01); wall 9 and 14 minutes for the 3 strain units at Vi = 0.1 and
# 0.05, and 3.3e-4 strain/s at 0.01 (2.5 hours for its 3 units); Vi = 0.005 and 0.001 cost
# more again. `wetshear plan` models the file at ~1.8 h on an idle machine, an underestimate
# below Vi = 0.05 (docs/benchmarks.md, issue 26).
name: frictional_suspension_small
engine: suspension
output: ../runs/frictional_suspension_small
base:
  N: 500
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
  mu: 0.5
  tangential_lubrication: true
grid:
  Vi: [0.1, 0.05, 0.01, 0.005, 0.001]
seeds: [1]
stop: {strain: 3}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 0.25, every_seconds: 300}
init: {chain: Vi, from: larger}
executor: {kind: local, jobs: 1}
