"""The ``dem`` engine: sheared wet frictional spheres (SPEC §1)."""
