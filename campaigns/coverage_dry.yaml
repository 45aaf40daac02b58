# Coverage of the error bars, dry (issue 27, item 1; docs/measurements.md "Coverage"): the
# coverage.yaml state without liquid (P* = inf: no capillary force; N = 500, I = 0.1,
# Hertz-Mindlin mu = 0.3, kappa = 8400, zeta = 0.98), R replicas, each from a fresh random
# packing (its seed), sheared 20 strain units; scripts/error_bar_coverage.py truncates every
# run's series at total strains 5, 10 and 20, re-analyses each truncation as a run of that
# length (transient, blocking, drift) and reports for mu*, Phi and z_c the share of the
# replicas whose mean lies within its own 1-sigma bar of the replica mean (~0.68 when the
# bars are right) and the replicas' spread over their median bar (~1).
# Cost: see docs/measurements.md (about one coverage.yaml run each). One run at a time, one core:
# NUMBA_NUM_THREADS=1 python scripts/error_bar_coverage.py campaigns/coverage_dry.yaml --run --compare
name: coverage_dry
engine: dem
output: ../runs/coverage_dry
base:
  N: 500
  I: 0.1
  Pstar: .inf
  mu: 0.3
  kappa: 8400
  zeta: 0.98
grid: {}
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
stop: {strain: 20}
sample: {every_strain: 0.01, microstructure_every_strain: 5.0}
checkpoint: {every_strain: 5.0, every_seconds: 300}
init: {packing: random}
executor: {kind: local, jobs: 1}
