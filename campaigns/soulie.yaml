# Chapter-2 variant: Soulie et al. capillary force law (T1.26-1.27) instead of Maugis,
# same V = 1e-3 a^3 and rupture rule; wet runs only (the dry runs do not depend on the law).
name: chapter2-soulie
engine: dem
output: ../runs/chapter2-soulie
base:
  N: 4000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: soulie, rupture: cube_root, hysteresis: true}
grid:
  I: [1.0e-3, 3.16228e-3, 1.0e-2, 3.16228e-2, 0.1, 0.316228]
  Pstar: [0.436, 1, 2, 5, 10]
seeds: [1]
stop: {strain: 400, rel_error: 0.01, min_strain: 50}
init: {chain: I, from: larger}
