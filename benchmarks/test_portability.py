"""Results across CPU targets (docs/decisions.md, "Results across CPUs").

The kernels compiled for numba's ``generic`` target (baseline x86-64: SSE2, no AVX, no
FMA) give bit for bit what this process's kernels give (x86-64-v3 by default, or the
host): element quality, energy, transformation and smoothing in float64 and float32, and
GETMe on the shipped sample mesh. A fresh compilation for another target is about a
minute, so this runs in the benchmark step (``--bench-smoke`` included), not in the
default test run.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import hashlib, sys, numpy as np, hepsmooth as hs
def digest(a):
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]
rng = np.random.default_rng(5)
H = hs.elements.regular_pyramid() + 0.3 * rng.standard_normal((300, 7, 3))
out = [digest(hs.mean_ratio(H)), digest(hs.energy(H)), digest(hs.transform(H)),
       digest(hs.smooth(H)), digest(hs.smooth(H.astype(np.float32)))]
out.append(digest(hs.smooth_mesh(hs.read(sys.argv[1])).points))
print(" ".join(out))
"""


def _digests(env: dict[str, str]) -> list[str]:
    sample = str(ROOT / "data" / "honeycomb_distorted.vtu")
    res = subprocess.run([sys.executable, "-c", SCRIPT, sample], env=env, cwd=ROOT,
                         capture_output=True, text=True, check=True)  # fmt: skip
    return res.stdout.split()


def test_the_generic_target_gives_the_same_bits(tmp_path):
    here = _digests(dict(os.environ))
    generic = {**os.environ, "NUMBA_CPU_NAME": "generic", "NUMBA_CPU_FEATURES": "",
               "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # fmt: skip
    assert _digests(generic) == here
    assert len(here) == 6
