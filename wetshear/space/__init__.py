"""The sheared periodic (Lees–Edwards) cell and the neighbour search in it.

The one place that knows about image shifts (STYLE.md §1, the jax-md ``space`` idea):

* :mod:`wetshear.space.lees_edwards` — nearest image, wrap, affine (streaming) velocity,
  image velocity, in unit-cube coordinates (the ``dem`` engine) and in real coordinates
  (the ``suspension`` engine, the measurements); numba functions, callable from compiled
  kernels and from Python;
* :mod:`wetshear.space.neighbours` — the cell list across the sheared boundary, used by
  both engines' pair searches, the packings and the measurements.

Everything else calls these functions; nothing else re-derives an image shift.
"""
