# Coverage of the error bars of the suspension engine (issue 27, item 1; docs/measurements.md
# "Coverage"): R = 24 replicas of one state point of the frictionless suspension (N = 300,
# pressure imposed, Vi = 0.01, bidisperse 1:1.4 with equal volumes, the engine's defaults
# otherwise), each from a fresh random packing (its seed), sheared 20 strain units.
# Bidisperse because equal spheres order under shear here: without the polydispersity line
# (the SPEC's equal spheres) 12 of 24 replicas crystallised within 20 strain (global Q6
# 0.32-0.44 against 0.05-0.25, Phi 0.604-0.641 against 0.597-0.600; docs/measurements.md),
# and a coverage test of a state that changes phase measures the transition, not the bars. scripts/error_bar_coverage.py truncates every
# run's series at total strains 5, 10 and 20, re-analyses each truncation as a run of that
# length (transient, blocking, drift) and reports for mu*, Phi, z_c and eta_r the share of
# the replicas whose mean lies within its own 1-sigma bar of the replica mean (~0.69 for
# R = 24 when the bars are right) and the replicas' spread over their median bar (~1).
# Cost: ~2.5 min of one core per run (24 runs: ~1 core-hour); one run at a time, one core:
# NUMBA_NUM_THREADS=1 python scripts/error_bar_coverage.py campaigns/coverage_suspension.yaml --run --compare
name: coverage_suspension
engine: suspension
output: ../runs/coverage_suspension_bidisperse
base:
  N: 300
  control: pressure
  Vi: 0.01
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
  polydispersity: {size_ratio: 1.4}
grid: {}
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
stop: {strain: 20}
sample: {every_strain: 0.01, microstructure_every_strain: 5.0}
checkpoint: {every_strain: 5.0, every_seconds: 300}
init: {packing: random}
executor: {kind: local, jobs: 1}
