# Coverage of the error bars, chained runs (issue 27, item 1; docs/measurements.md
# "Coverage"): the coverage.yaml state (N = 500, P* = 1, maugis_classic, V = 1e-3), R
# replicas, each a chain I = 0.316 -> 0.1 (its seed: a fresh random packing sheared 20 strain
# units at I = 0.316, whose final state starts the I = 0.1 run). scripts/error_bar_coverage.py
# analyses the final link of each chain (I = 0.1): it truncates that run's series at strains
# 5, 10 and 20, re-analyses each truncation as a run of that length (transient, blocking,
# drift) and reports for mu*, Phi and z_c the share of the replicas whose mean lies within
# its own 1-sigma bar of the replica mean (~0.68 when the bars are right) and the replicas'
# spread over their median bar (~1).
# Cost: see docs/measurements.md (one chain ~ one coverage.yaml run plus a third for the
# I = 0.316 link). One run at a time, one core:
# NUMBA_NUM_THREADS=1 python scripts/error_bar_coverage.py campaigns/coverage_chained.yaml --run --compare
name: coverage_chained
engine: dem
output: ../runs/coverage_chained
base:
  N: 500
  Pstar: 1
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [0.1, 0.316228]
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
stop: {strain: 20}
sample: {every_strain: 0.01, microstructure_every_strain: 5.0}
checkpoint: {every_strain: 5.0, every_seconds: 300}
init: {chain: I, from: larger}
executor: {kind: local, jobs: 1}
