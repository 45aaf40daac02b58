# Coverage of the error bars in the slow regime (issue 27, item 1; docs/measurements.md
# "Coverage"): as campaigns/coverage.yaml (dem, N = 500, P* = 1, fresh random packings,
# 20 strain units each) at I = 0.01, where a unit of strain costs ten times the steps of
# I = 0.1. R = 24 replicas; scripts/error_bar_coverage.py truncates each series at 5, 10 and
# 20 strain and reports coverage and spread/bar for mu*, Phi and z_c.
# Cost: see docs/measurements.md (about 8 min of one core per run: ~3.2 core-hours for 24).
# NUMBA_NUM_THREADS=1 python scripts/error_bar_coverage.py campaigns/coverage_quasistatic.yaml --run --compare
name: coverage_quasistatic
engine: dem
output: ../runs/coverage_quasistatic
base:
  N: 500
  I: 0.01
  Pstar: 1
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid: {}
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
stop: {strain: 20}
sample: {every_strain: 0.01, microstructure_every_strain: 5.0}
checkpoint: {every_strain: 5.0, every_seconds: 300}
init: {packing: random}
executor: {kind: local, jobs: 1}
