"""The ``suspension`` engine: dense non-Brownian suspensions with pair lubrication (SPEC §2)."""
