# The embedded default campaign of `make run` (PRODUCT.md): small N, a few I and P*
# (dry included), enough points for the per-P* fits mu*(I), Phi(I) (4 values of I, one
# degree of freedom per law) and the quasi-static P* laws (3 values of P*, dry = asymptote).
# Sized to finish in under 10 minutes on 2 cores: measured cost of the DEM engine on a
# loaded 2-core machine ~0.004 s x N / I per unit strain per run, so this grid is
# ~6 x 0.004 x 300 x (20 + 10 + 5 + 2.5) x 3 ~ 800 s of CPU (N, I and the strains are the
# knobs to tune).
name: quickstart
engine: dem
output: ../runs/quickstart
base:
  N: 300
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis, rupture: cube_root, hysteresis: true}
grid:
  I: [0.05, 0.1, 0.2, 0.4]
  Pstar: [1, 5, .inf]
seeds: [1]
stop: {strain: 6, rel_error: 0.02, min_strain: 3}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 1.0, every_seconds: 120}
# each P* is a chain from the largest I down: shorter transients at small I (SPEC 1.6)
init: {chain: I, from: larger}
executor: {kind: local, jobs: 2}
