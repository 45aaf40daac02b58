# Strong cohesion P* = 0.1: the flow localizes for N = 4000 (SPEC 1.1, section 3). The
# runs are flagged localized (<Delta>_t > 0.05) and left out of the fits by default
# (`wetshear analyse --include-localized` to use them); see the Delta(gamma) and velocity
# profile figures.
name: localization
engine: dem
output: ../runs/localization
base:
  N: 4000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [1.0e-3, 1.0e-2, 0.1]
  Pstar: [0.1]
seeds: [1]
stop: {strain: 200, rel_error: 0.01, min_strain: 50}
# a frame of the cell every 5 strain (trajectory.gsd, ~0.7 MB each): the band forming
sample: {every_strain: 0.01, microstructure_every_strain: 0.5, snapshots: {every_strain: 5}}
init: {chain: I, from: larger}
