# A small suspension campaign that runs in a few minutes on 2 cores: N = 500, three
# viscous numbers chained from the largest, with and without the one-body Stokes drag
# (SPEC 2.3 asks to show that mu*, Phi do not depend on it at Phi >~ 0.55).
name: suspension_quick
engine: suspension
output: ../runs/suspension_quick
base:
  N: 500
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
grid:
  stokes_drag: [true, false]
  Vi: [0.1, 0.05, 0.03]
seeds: [1]
stop: {strain: 2}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 0.5, every_seconds: 120}
init: {chain: Vi, from: larger}
executor: {kind: local, jobs: 2}
