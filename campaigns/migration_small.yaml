# The cut-down variant of migration.yaml for a 2-core machine (< 30 minutes wall on an idle
# one): N = 1000 and 10 strain units per run, the same axes (P* = 0.1 and 1, I = 0.1 and
# 0.01 chained from 0.1, constant V against migration with chi = 0.8 at the same total
# liquid). Too small and too short for published numbers (error bars from a few strain
# units; at N = 1000 the P* = 0.1 band need not form as at N = 4000): a first comparison.
name: migration_small
engine: dem
output: ../runs/migration_small
base:
  N: 1000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [1.0e-2, 0.1]
  Pstar: [0.1, 1]
  # every key of the block written out (its defaults: docs/migration.md)
  capillary.migration: [null, {chi: 0.8, V_max: null, V_min: 1.0e-3, film: null, saturation: null}]
seeds: [1]
stop: {strain: 10}
sample: {every_strain: 0.01, microstructure_every_strain: 0.25}
checkpoint: {every_strain: 1.0, every_seconds: 120}
init: {chain: I, from: larger}
executor: {kind: local, jobs: 2}
