# The chapter-2 wet-granular campaign (SPEC 1.1 table): N = 4000 Hertz-Mindlin spheres with
# Maugis capillary bridges in the classical radius form (maugis_classic; why: docs/validation.md),
# V = 1e-3 a^3, D0 = V^(1/3), hysteresis on.
# I spans 1e-4 ... 0.562 in factors of sqrt(10) (10^-4 ... 10^-0.5, plus 10^-0.25 = 0.562,
# the largest I of the study); P* = 0.436, 1, 2, 5, 10 and dry (inf).
# Stop (SPEC 1.9): strains > 400 were used at I = 0.562 and > 50 at I = 1e-3; here a run
# stops when the blocking error of mu* is below 1 % of mu* (after at least 50 strain
# units), and at the latest at strain 400.
name: chapter2
engine: dem
output: ../runs/chapter2
base:
  N: 4000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [1.0e-4, 3.16228e-4, 1.0e-3, 3.16228e-3, 1.0e-2, 3.16228e-2, 0.1, 0.316228, 0.562341]
  Pstar: [0.436, 1, 2, 5, 10, .inf]
seeds: [1]
stop: {strain: 400, rel_error: 0.01, min_strain: 50}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 1.0, every_seconds: 300}
init: {chain: I, from: larger}
