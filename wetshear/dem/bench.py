"""Moved to :mod:`wetshear.bench.dem` (issue 14: benchmark tooling out of the engine).

Only ``wetshear/cli.py`` still imports ``bench_command`` from here; delete this module
once it imports :func:`wetshear.bench.dem.bench_command`.
"""

from wetshear.bench.dem import bench_command  # noqa: F401
