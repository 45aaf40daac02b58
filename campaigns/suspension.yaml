# The dense-suspension campaign (SPEC 2.5): N = 1372 frictionless spheres, pair
# lubrication (g_min = 1e-4 a, g_max = 0.1 a) plus stiff contacts (kappa = 1e5), pressure
# imposed (L2 free), Vi = 0.1 ... 0.0005 as in the study and on to 1e-4, each run starting
# from the final state at the next larger Vi. Cost with the default error step rule
# (docs/benchmarks.md): steps per unit strain ~1.6e3 at Vi = 0.1, ~1.3e4 at 1e-3, ~2e4 at
# 5e-4 (measured at N = 500; somewhat more at N = 1372), at ~25 ms per step on one core.
# campaigns/suspension_small.yaml is the same at N = 500.
name: suspension
engine: suspension
output: ../runs/suspension
base:
  N: 1372
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
grid:
  Vi: [0.1, 0.05, 0.01, 0.005, 0.001, 0.0005, 0.0001]
seeds: [1]
stop: {strain: 20, rel_error: 0.02, min_strain: 5}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
init: {chain: Vi, from: larger}
