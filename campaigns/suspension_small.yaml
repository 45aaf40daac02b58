# The suspension campaign cut down to N = 500 and extended to Vi = 1e-4 (SPEC 2.5, 2.6):
# frictionless spheres, pair lubrication (g_min = 1e-4 a, g_max = 0.1 a), stiff contacts
# (kappa = 1e5), pressure imposed, each Vi chained from the final state at the next larger
# one, 5 strain units each. It shows the approach to the frictionless critical state
# (mu* falling towards ~0.1, Phi rising towards ~0.64) as Vi decreases and the viscosity
# divergence. Cost with the default error step rule (docs/suspension.md): ~1.8e3 steps per
# unit strain at Vi = 0.1 up to ~5e4 at Vi = 1e-4; about an hour in all on one core.
name: suspension_small
engine: suspension
output: ../runs/suspension_small
base:
  N: 500
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
grid:
  Vi: [0.1, 0.05, 0.01, 0.005, 0.001, 0.0005, 0.0001]
seeds: [1]
stop: {strain: 5}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 0.25, every_seconds: 300}
init: {chain: Vi, from: larger}
executor: {kind: local, jobs: 1}
