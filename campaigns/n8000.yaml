# Chapter-2 size check: N = 8000 instead of 4000 on a subset of the (I, P*) grid; the
# values must agree with chapter2.yaml within error bars where the flow is homogeneous.
name: chapter2-n8000
engine: dem
output: ../runs/chapter2-n8000
base:
  N: 8000
  mu: 0.3
  kappa: 8400
  zeta: 0.98
  V: 1.0e-3
  capillary: {law: maugis_classic, rupture: cube_root, hysteresis: true}
grid:
  I: [1.0e-3, 1.0e-2, 0.1]
  Pstar: [0.436, 1, 10, .inf]
seeds: [1]
stop: {strain: 400, rel_error: 0.01, min_strain: 50}
init: {chain: I, from: larger}
