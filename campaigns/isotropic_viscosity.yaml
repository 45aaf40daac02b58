# Isotropic-suspension viscosity eta_i(Phi) (SPEC 2.6): fixed-volume (rate-controlled)
# configurations at the target Phi, no contacts; the viscosity of the isotropic
# (unsheared) structure is the instantaneous shear stress at the start, so the runs are
# very short. Compared with Sierou & Brady (2002) Stokesian-dynamics values in the
# eta/eta0(Phi) figure of the suspension campaign (analyse looks for this campaign's
# dataset next to the suspension one: runs/isotropic_viscosity/dataset.nc).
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
grid:
  Phi: [0.40, 0.45, 0.50, 0.55, 0.58, 0.60]
seeds: [1, 2, 3]
stop: {strain: 0.01}
sample: {every_strain: 0.001, microstructure_every_strain: 0.005}
