# The study's closing claim extended to friction (issue 26, SPEC 2.7 and 3): in the
# quasi-static limit Vi -> 0 a suspension of frictional grains should reach the critical
# state of the dry grains with the same friction (dry DEM, mu = 0.3: mu0* ~ 0.33-0.34,
# Phi0 ~ 0.60). N = 500 grains with mu = 0.3 and tangential lubrication, pressure imposed,
# Vi = 0.1 ... 1e-3 chained from larger Vi, 3 strain units each; `wetshear analyse` fits
# mu*(Vi) = mu0* + c Vi^alpha and 1/Phi = 1/Phi0 + e Vi^nu (SPEC 2.6, 1.10), whose
# mu0*, Phi0 docs/validation.md compares with the dry values. Cost: see docs/benchmarks.md
# (the frictional engine's CPU per unit strain); about an hour on one core.
name: frictional_limit
engine: suspension
output: ../runs/frictional_limit
base:
  N: 500
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
  mu: 0.3
  tangential_lubrication: true
grid:
  Vi: [0.1, 0.03, 0.01, 0.003, 0.001]
seeds: [1]
stop: {strain: 3}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 0.25, every_seconds: 300}
init: {chain: Vi, from: larger}
executor: {kind: local, jobs: 1}
