"""Session-wide test set-up. Area fixtures live in tests/<area>/conftest.py."""

import os

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")
