# Isotropic-suspension viscosity eta_i(Phi) (SPEC 2.6): random packings at the target Phi
# (gaps >= 0.01 a), equilibrated as a hard-sphere fluid by event-driven MD (~50 collisions
# per grain, `equilibrate_collisions`), then sheared at fixed volume (rate control, no
# contacts present). The isotropic viscosity is the instantaneous shear stress of that
# structure, so each run covers only a strain of 5e-4 (structure unchanged, a handful of
# samples); three seeds give the scatter. Compared with the sheared suspension in its
# eta/eta0(Phi) figure (analyse finds this dataset next to the suspension one:
# runs/isotropic_viscosity/dataset.nc) and with Sierou & Brady (2002), whose Stokesian
# dynamics include far-field hydrodynamics.
name: isotropic_viscosity
engine: suspension
output: ../runs/isotropic_viscosity
base:
  N: 1372
  control: rate
  Vi: 0.01
  kappa: 1.0e5
  g_min: 1.0e-4
  g_max: 0.1
  stokes_drag: true
  equilibrate_collisions: 50
grid:
  Phi: [0.40, 0.45, 0.50, 0.55, 0.58, 0.60]
seeds: [1, 2, 3]
stop: {strain: 5.0e-4}
sample: {every_strain: 1.0e-4, microstructure_every_strain: 5.0e-4}
checkpoint: {every_strain: 5.0e-4, every_seconds: 300}
