# Cut-down chapter-2 campaign (issue 10 §5): the chapter2.yaml model (Hertz-Mindlin,
# mu = 0.3, kappa = 8400, zeta = 0.98, Maugis bridges (maugis_classic) V = 1e-3 a^3, D0 = V^(1/3),
# hysteresis) with N = 500, I = 0.562 ... 0.01 in factors of sqrt(10) (0.178 skipped below
# 0.316), P* = 1 and dry, each P* a chain from the largest I down (SPEC 1.6).
# Sized for 2 cores: about 20-25 minutes wall (the two chains run side by side; the
# I = 0.01 runs take most of it). Compare its fit table with SPEC 3 (docs/validation.md).
name: chapter2_small
engine: dem
output: ../runs/chapter2_small
base:
  N: 500
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [1.0e-2, 3.16228e-2, 0.1, 0.316228, 0.562341]
  Pstar: [1, .inf]
seeds: [1]
stop: {strain: 20, rel_error: 0.01, min_strain: 10}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 1.0, every_seconds: 120}
init: {chain: I, from: larger}
executor: {kind: local, jobs: 2}
