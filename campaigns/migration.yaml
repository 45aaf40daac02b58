# Liquid migration (SPEC 1.11, docs/migration.md, issue 30) against the study's constant
# bridge volume, at the same total liquid: every bridge holds V = 1e-3 a^3 (capillary.migration
# null: the chapter-2 / localization runs, the same run ids) or the liquid migrates
# (films per grain, a volume per bridge, chi = 0.8 of a ruptured bridge's liquid handed at once
# to the grains' other bridges). The migration block's default liquid is V times the bridges
# the constant-V engine forms at the first step (the contacts of the initial packing): the
# same total liquid as the constant-V run at its start (its S_w, T2.2, then follows z and Phi).
# P* = 1 (homogeneous) and P* = 0.1 (the localized case of the study): does the liquid leave
# the band? Compare w_band and w_outside (result.json, dataset), mu*, Phi, z_d and the
# bridge-volume pdf. Cut-down variant for 2 cores: migration_small.yaml.
name: migration
engine: dem
output: ../runs/migration
base:
  N: 4000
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
stop: {strain: 100, rel_error: 0.01, min_strain: 30}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
checkpoint: {every_strain: 1.0, every_seconds: 300}
init: {chain: I, from: larger}
