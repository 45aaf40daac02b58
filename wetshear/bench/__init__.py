"""Benchmark tooling and peer I/O, kept out of the engine packages.

* :mod:`wetshear.bench.dem` — throughput of the ``dem`` engine (``wetshear bench``,
  ``scripts/bench.py``, ``scripts/bench_dem_vs_lammps.py``);
* :mod:`wetshear.bench.lammps_io` — LAMMPS data files of the DEM peer (start states of the
  benchmark, peer comparisons).

Sits above the engines: it may import ``wetshear.dem``, never the reverse.
"""
