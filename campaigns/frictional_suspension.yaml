# The frictional dense-suspension study (issue 26; SPEC 2.7): N = 1372 spheres with Coulomb
# friction mu = 0.5 (tangential contact spring K_T = 0.5 K_N, contact relaxation 1e-3: the
# engine defaults) and tangential pair lubrication on top of the normal one (g_min = 1e-4 a,
# g_max = 0.1 a), stiff contacts (kappa = 1e5), pressure imposed (L2 free), so the viscous
# number is J = eta0 gamma_dot / P = Vi as in the pressure-imposed experiments of Boyer,
# Guazzelli & Pouliquen (PRL 107, 188301, 2011), whose law
#   mu(J) = mu1 + (mu2 - mu1)/(1 + J0/J) + J + (5/2) phi_m J^(1/2),  phi(J) = phi_m/(1 + J^(1/2))
# (mu1 = 0.32, mu2 = 0.7, J0 = 0.005, phi_m = 0.585) is the comparison (figure
# frictional_rheology; its J and J^(1/2) terms are long-range hydrodynamics, absent from a
# pair-lubrication model). As Vi -> 0 mu* should approach the critical state of dry grains of
# the same friction and Phi a jamming fraction below random close packing.
# Vi = 0.1 ... 1e-4 as in suspension.yaml, each run starting from the final state at the next
# larger Vi. Cost (steps per unit strain, time per step): see docs/benchmarks.md.
# campaigns/frictional_suspension_small.yaml is a cut-down version at N = 500.
name: frictional_suspension
engine: suspension
output: ../runs/frictional_suspension
base:
  N: 1372
  control: pressure
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
  mu: 0.5
  tangential_lubrication: true
grid:
  Vi: [0.1, 0.05, 0.01, 0.005, 0.001, 0.0005, 0.0001]
seeds: [1]
stop: {strain: 20, rel_error: 0.02, min_strain: 5}
sample: {every_strain: 0.01, microstructure_every_strain: 0.5}
init: {chain: Vi, from: larger}
