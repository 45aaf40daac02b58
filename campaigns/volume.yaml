# Chapter-2 variant: meniscus volume V = 1e-6 ... 1e-2 a^3 with D0 = V^(1/3) (cube_root);
# a reduced I, P* grid (the V dependence is what is looked at).
name: chapter2-volume
engine: dem
output: ../runs/chapter2-volume
base:
  N: 4000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  V: {logspace: [-6, -2, 5]}
  I: [1.0e-3, 1.0e-2, 0.1]
  Pstar: [0.436, 1, 10]
seeds: [1]
stop: {strain: 400, rel_error: 0.01, min_strain: 50}
init: {chain: I, from: larger}
