"""wetshear — steady-shear campaigns of wet granular materials and dense suspensions."""

import os as _os

# Numba's default TBB layer costs ~0.7 ms per parallel launch with 2 threads, the OpenMP
# layer ~2.5 us (measured on the 2-core development machines); must be set before numba
# is imported anywhere.
_os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

__version__ = "0.1.0"
