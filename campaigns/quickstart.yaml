# The embedded default campaign of `make run` (PRODUCT.md): small N, a few I and P*
# (dry included), enough points for the per-P* fits mu*(I), Phi(I) (5 values of I: two
# degrees of freedom per law) and the quasi-static P* laws (3 values of P*, dry = asymptote).
# Measured on the 2-core development machine (idle): N = 300, strain 6 cost 27 s at
# I = 0.05 (wet), scaling ~ N/I; this grid takes ~5-6 minutes wall on 2 cores
# (three chains along I on 2 workers). N, I and the strains are the knobs.
name: quickstart
engine: dem
output: ../runs/quickstart
base:
  N: 300
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [0.02, 0.05, 0.1, 0.2, 0.4]
  Pstar: [1, 5, .inf]
seeds: [1]
stop: {strain: 8, rel_error: 0.02, min_strain: 4}
# snapshots: frames of the cell in each run's trajectory.gsd (docs/snapshots.md)
sample: {every_strain: 0.01, microstructure_every_strain: 0.5, snapshots: {every_strain: 1.0}}
checkpoint: {every_strain: 1.0, every_seconds: 120}
# each P* is a chain from the largest I down: shorter transients at small I (SPEC 1.6)
init: {chain: I, from: larger}
executor: {kind: local, jobs: 2}
