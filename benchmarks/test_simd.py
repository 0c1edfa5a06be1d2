"""The element kernels compile to SIMD code (x86-64 only: the check reads its assembly).

``benchmarks/simd.py`` compiles the kernels afresh and counts the packed floating-point
instructions (2-16 lanes each) in what LLVM generated; a kernel whose loops stayed
scalar has none. Runs in the ``--bench-smoke`` step (a full compilation, ~1.5 min).
"""

from __future__ import annotations

import platform

import pytest
import simd

#: Kernels that stay scalar, and why (docs/simd.md): the regularity measures need an
#: eigenvector (``acos``/``cos``, no vector libm in numba's LLVM).
SCALAR = {"regularity"}

#: Fewest packed instructions of a kernel whose main loops vectorized (a scalar build has
#: none; the vectorized ones have 30 to 230).
MIN_PACKED = 20


@pytest.mark.skipif(
    platform.machine().lower() not in ("x86_64", "amd64"), reason="reads x86-64 assembly"
)
def test_element_kernels_compile_to_packed_simd():
    result = simd.fresh_measure(n=2000)  # the quick comparison run reuses this result
    assert result["isa"]["vector ISA"] in ("AVX2", "AVX-512", "SSE")
    for row in result["kernels"]:
        packed = sum(v for k, v in row.items() if k.startswith("packed"))
        if row["kernel"] in SCALAR:
            continue
        assert packed >= MIN_PACKED, (row, simd.markdown(result))
