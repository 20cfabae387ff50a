"""The numpy internal the suite borrows: the one module that names it (docs/portable_numbers.md).

Written against numpy 2.5.5, the version pinned in constraints.txt; tests/test_borrowed_internals.py
fails if another is installed or the name below is gone or no longer answers as it does here.

numpy reports which of its run-time dispatch targets the CPU and NPY_ENABLE_CPU_FEATURES leave
enabled only through `numpy._core._multiarray_umath.__cpu_features__` (a dict of feature name ->
enabled; `numpy.show_runtime()` prints it but returns nothing).
"""

from __future__ import annotations

DISTRIBUTION = "numpy"
WRITTEN_AGAINST = "2.5.5"
X86_LEVELS = ("X86_V2", "X86_V3", "X86_V4")  # numpy's x86-64 feature groups


def enabled_x86_levels() -> list[str]:
    """numpy's x86-64 feature levels enabled in this process (X86_V3 absent: no AVX2/FMA3 kernels);
    [] on another architecture."""
    from numpy._core._multiarray_umath import __cpu_features__

    return [level for level in X86_LEVELS if __cpu_features__.get(level)]
