# Chapter-2 variant: "truncated Maugis" -- same meniscus volume V = 1e-3 a^3 but rupture
# distance D0 = 0 (bridges only between touching grains) and D0 = 0.01 a (SPEC 1.1, 1.3).
name: chapter2-d0
engine: dem
output: ../runs/chapter2-d0
base:
  N: 4000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, hysteresis: true}
grid:
  capillary.rupture: [0.0, 0.01]
  I: [1.0e-3, 3.16228e-3, 1.0e-2, 3.16228e-2, 0.1, 0.316228]
  Pstar: [0.436, 1, 2, 5, 10]
seeds: [1]
stop: {strain: 400, rel_error: 0.01, min_strain: 50}
init: {chain: I, from: larger}
