#!/bin/sh
# Optional: CHOLMOD bindings for the suspension engine's sparse Cholesky.
# Needs the SuiteSparse headers; scikit-sparse 0.5 does not build against Debian 12's
# SuiteSparse 5.12, so we ask for <0.5. Never fatal: the engine falls back to scipy.
PY=${1:-python3}
# CHOLMOD's supernodal factorization runs on the system BLAS; Debian's default reference BLAS
# makes it ~3x slower than single-threaded OpenBLAS (suspension engine, docs/suspension.md).
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && ! dpkg -s libopenblas0-serial >/dev/null 2>&1; then
  apt-get install -y -qq libopenblas0-serial >/dev/null 2>&1 || true
fi
if "$PY" -c "import sksparse.cholmod" 2>/dev/null; then exit 0; fi
if [ ! -e /usr/include/suitesparse/cholmod.h ] && command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  (apt-get install -y -qq libsuitesparse-dev >/dev/null 2>&1 || \
   (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libsuitesparse-dev >/dev/null 2>&1)) || true
fi
if [ -e /usr/include/suitesparse/cholmod.h ]; then
  "$PY" -m pip install --quiet "scikit-sparse<0.5" || echo "note: scikit-sparse failed to build; suspension engine uses scipy"
else
  echo "note: SuiteSparse headers not available; suspension engine uses scipy's sparse solvers"
fi
exit 0
