# Chapter-2 variant: no bridge hysteresis -- a bridge exists whenever the gap is below D0
# (instead of forming at contact and breaking beyond D0), SPEC 1.3.
name: chapter2-no-hysteresis
engine: dem
output: ../runs/chapter2-no-hysteresis
base:
  N: 4000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: false}
grid:
  I: [1.0e-3, 3.16228e-3, 1.0e-2, 3.16228e-2, 0.1, 0.316228]
  Pstar: [0.436, 1, 2, 5, 10]
seeds: [1]
stop: {strain: 400, rel_error: 0.01, min_strain: 50}
init: {chain: I, from: larger}
