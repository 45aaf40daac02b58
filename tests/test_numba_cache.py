"""An edit of an njit function that a cached kernel calls from another module is seen by the
next process (wetshear.numba_cache), not hidden by numba's cache of the caller."""

from __future__ import annotations

import subprocess
import sys
import textwrap

MAIN = textwrap.dedent("""
    import numba as nb
    from wetshear.numba_cache import refresh_if_changed
    from pkg.dep import law

    @nb.njit(cache=True)
    def kernel(x):
        return law(x) + 1.0

    refresh_if_changed(globals(), ["pkg.dep"])
""")

DEP = textwrap.dedent("""
    import numba as nb

    @nb.njit(cache=True, inline="always")
    def law(x):
        return {value} * x
""")


def _run(root):
    code = "import sys; sys.path.insert(0, sys.argv[1]); from pkg.main import kernel; print(kernel(2.0))"
    out = subprocess.run([sys.executable, "-c", code, str(root)], capture_output=True, text=True,
                         check=True, timeout=300)
    return float(out.stdout.strip().splitlines()[-1])


def test_editing_an_inlined_dependency_recompiles_the_cached_caller(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "main.py").write_text(MAIN)
    (pkg / "dep.py").write_text(DEP.format(value="3.0"))
    assert _run(tmp_path) == 7.0
    assert _run(tmp_path) == 7.0  # from the cache
    assert list((pkg / "__pycache__").glob("main.*.nbi"))
    (pkg / "dep.py").write_text(DEP.format(value="10.0"))  # main.py untouched
    assert _run(tmp_path) == 21.0


def test_the_dependencies_are_the_modules_of_the_njit_code_called():
    from wetshear.dem import kernel
    from wetshear.numba_cache import njit_dependencies

    # (wetshear.pairs: the objective rotation of the tangential spring, shared with the
    # suspension engine's frictional contacts; wetshear.dem.migration: the per-bridge volumes
    # and law constants of liquid migration, issue 30)
    assert njit_dependencies(vars(kernel)) == {"wetshear.dem.capillary", "wetshear.dem.contact",
                                               "wetshear.dem.migration",
                                               "wetshear.dem.neighbours", "wetshear.pairs",
                                               "wetshear.space.lees_edwards"}
