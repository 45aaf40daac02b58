# Audit of the cohesive model (issue 10 §3): which capillary law, rupture distance and
# normal clamp reproduce the study's statements (SPEC 1.3): (i) Maugis and Soulie give the
# same mu*, Phi at V = 1e-3 a^3; (ii) D0 -> D0/10 lowers mu* by ~10 %, D0 = 0 by > 20 %,
# Phi hardly moving; (iii) V from 2e-4 to 1e-2 a^3 changes Phi by < 1 % and mu* by ~20 %.
# One point in I (0.1), N = 1000, strain 12 from fresh packings: ~2 min per run on one
# core, 25 runs, ~25-30 minutes on 2 cores (the N = 4000 finite-size run is ~4x a run).
name: cohesion_audit
engine: dem
output: ../runs/cohesion_audit
base:
  I: 0.1
  mu: 0.3
  kappa: 8400
  zeta: 0.98
grid:
  capillary.law: [maugis, maugis_classic, soulie]
  Pstar: [0.436, 1, 5, .inf]
  capillary.rupture: [cube_root, 0.01, 0.0]
  V: [1.0e-3, 2.0e-4, 1.0e-2]
  normal_clamp: [true, false]
  N: [1000, 4000]
# the main table: every law at P* = 0.436, 1, 5 (dry once) ...
exclude:
  - {capillary.rupture: [0.01, 0.0]}
  - {V: [2.0e-4, 1.0e-2]}
  - {normal_clamp: false}
  - {N: 4000}
  - {Pstar: .inf, capillary.law: [maugis_classic, soulie]}
# ... then the variants at P* = 1 for every law: D0/10 and D0 = 0, V = 2e-4 and 1e-2, and
# (maugis only) the bare normal law without clamp and the N = 4000 finite-size check
include:
  - {capillary.rupture: [0.01, 0.0], Pstar: 1, V: 1.0e-3, normal_clamp: true, N: 1000}
  - {V: [2.0e-4, 1.0e-2], Pstar: 1, capillary.rupture: cube_root, normal_clamp: true, N: 1000}
  - {normal_clamp: false, Pstar: [1, .inf], capillary.law: maugis, capillary.rupture: cube_root, V: 1.0e-3, N: 1000}
  - {N: 4000, Pstar: 1, capillary.law: maugis, capillary.rupture: cube_root, V: 1.0e-3, normal_clamp: true}
seeds: [1]
stop: {strain: 12}
sample: {every_strain: 0.01, microstructure_every_strain: 1.0}
checkpoint: {every_strain: 2.0, every_seconds: 300}
executor: {kind: local, jobs: 2}
