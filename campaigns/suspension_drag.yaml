# Does the one-body Stokes drag change the steady state? (SPEC 2.3: show that mu*, Phi at
# Phi >~ 0.55 do not depend on it within error bars.) N = 500, pressure control,
# Vi = 0.01 and 0.001 (Phi ~ 0.58-0.60), with and without the drag, 8 strain units each,
# each chain starting from a fresh packing at Vi = 0.01. About 30 minutes on one core.
name: suspension_drag
engine: suspension
output: ../runs/suspension_drag
base:
  N: 500
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
grid:
  stokes_drag: [true, false]
  Vi: [0.01, 0.001]
seeds: [1]
stop: {strain: 8}
sample: {every_strain: 0.01, microstructure_every_strain: 1.0}
checkpoint: {every_strain: 0.5, every_seconds: 300}
init: {chain: Vi, from: larger}
executor: {kind: local, jobs: 1}
