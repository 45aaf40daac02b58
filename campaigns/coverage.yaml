# Coverage of the error bars (issue 27, item 1; docs/measurements.md "Coverage"): R
# replicas of one state point, each from a fresh random packing (its seed), sheared 20
# strain units; scripts/error_bar_coverage.py truncates every run's series at total strains 5, 10
# and 20, re-analyses each truncation as a run of that length (transient, blocking, drift)
# and reports for mu*, Phi and z_c the share of the replicas whose mean lies within its
# own 1-sigma bar of the replica mean (~0.68 when the bars are right) and the replicas'
# spread over their median bar (~1).
# Cost: 48.5 s CPU per run of 20 strain on one core (48 runs: 39 min of one core; 62 min wall under
# nice on the shared, loaded 2-core machine); docs/measurements.md. One run at a time, one core:
# NUMBA_NUM_THREADS=1 python scripts/error_bar_coverage.py --run --compare
name: coverage
engine: dem
output: ../runs/coverage
base:
  N: 500
  I: 0.1
  Pstar: 1
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid: {}
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48]
stop: {strain: 20}
sample: {every_strain: 0.01, microstructure_every_strain: 5.0}
checkpoint: {every_strain: 5.0, every_seconds: 300}
init: {packing: random}
executor: {kind: local, jobs: 1}
