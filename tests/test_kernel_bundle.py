"""The shipped compiled kernels and the portable CPU target (``hepsmooth.kernels.bundle``)."""

from __future__ import annotations

import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hepsmooth.kernels
from hepsmooth.kernels import bundle

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "data" / "honeycomb_distorted.vtu"
MANIFEST = bundle.read_manifest()

#: Prints the target the kernels were compiled for and numba's CPU name and features.
CODEGEN = (
    "from numba.core.registry import cpu_target as t; import hepsmooth.kernels.jit as j; "
    "c = t.target_context.codegen(); print(j.TARGET, c._get_host_cpu_name(), "
    "repr(c._tm_features))"
)


def _run(args: list[str], env: dict[str, str] | None = None, **kw) -> str:
    env = {k: v for k, v in {**os.environ, **(env or {})}.items() if v is not None}
    res = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True,
                         cwd=ROOT, check=True, **kw)  # fmt: skip
    return res.stdout.strip()


def _clean_env(tmp_path, **extra) -> dict[str, str | None]:
    """A fresh numba cache, no target of the caller's (the suite may run under one)."""
    return {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_CPU_NAME": None,
            "NUMBA_CPU_FEATURES": None, bundle.TARGET_ENV: None, bundle.SEED_ENV: None,
            **extra}  # fmt: skip


def _portable_here() -> bool:
    return bundle._host_has_portable_features()


def _bundle_loads_here() -> str | None:
    """Why the shipped kernels cannot load on this machine, or ``None``."""
    import numba

    if MANIFEST is None:
        return "no shipped kernels"
    if not _portable_here():
        return f"this CPU lacks {bundle.PORTABLE_CPU}'s features"
    for key, here in (("python", bundle.python_tag()), ("numba", numba.__version__)):
        if MANIFEST[key] != here:
            return f"the shipped kernels are for {key} {MANIFEST[key]}, this is {here}"
    return None


def test_the_shipped_kernels_match_the_kernel_sources():
    """A kernel changed without rebuilding the bundle fails here (the bundle would then be
    ignored and the first run compile for half a minute)."""
    assert MANIFEST is not None, "no hepsmooth/kernels/_bundle/manifest.json"
    assert MANIFEST["sources"] == bundle.source_digest(), (
        "the shipped kernels are older than the kernel sources: "
        "run `python -m tools.kernel_bundle`"
    )
    assert MANIFEST["cpu"] == bundle.PORTABLE_CPU
    for rel, functions in MANIFEST["functions"].items():
        assert (bundle.KERNELS / rel).is_file() and functions


def test_the_source_digest_sees_every_kernel_file(tmp_path):
    """Changing, adding or renaming a kernel file changes the digest; this module does not
    count (it compiles nothing)."""
    import shutil

    tree = tmp_path / "kernels"
    shutil.copytree(bundle.KERNELS, tree, ignore=shutil.ignore_patterns("__pycache__"))
    before = bundle.source_digest(tree)
    assert before == bundle.source_digest(tree)
    (tree / "geometry.py").write_text((tree / "geometry.py").read_text() + "\n")
    changed = bundle.source_digest(tree)
    (tree / "new.py").write_text("")
    added = bundle.source_digest(tree)
    assert len({before, changed, added}) == 3


@pytest.mark.skipif(not _portable_here(), reason=f"this CPU lacks {bundle.PORTABLE_CPU}")
def test_every_kernel_module_compiles_for_the_portable_target(tmp_path):
    """Whichever kernel module is imported first, numba's code generator is made for
    x86-64-v3 with its own features (not the host's): the target is chosen before any
    module makes numba start it."""
    modules = [m.name for m in pkgutil.walk_packages(hepsmooth.kernels.__path__,
                                                     "hepsmooth.kernels.")]  # fmt: skip
    from concurrent.futures import ThreadPoolExecutor

    assert len(modules) > 15
    env = _clean_env(tmp_path)
    with ThreadPoolExecutor(4) as pool:  # a process each: what matters is the first import
        outs = list(pool.map(lambda m: _run(["-c", f"import {m}; {CODEGEN}"], env), modules))
    for m, out in zip(modules, outs, strict=True):
        assert out == f"{bundle.PORTABLE_CPU} {bundle.PORTABLE_CPU} ''", m


def test_the_host_target_on_request_and_a_users_cpu_name_are_kept(tmp_path):
    import llvmlite.binding as ll

    host = ll.get_host_cpu_name()
    out = _run(["-c", CODEGEN], _clean_env(tmp_path, **{bundle.TARGET_ENV: "host"}))
    assert out.split()[:2] == ["host", host] and out.split()[2] != "''"
    out = _run(["-c", CODEGEN], _clean_env(tmp_path, NUMBA_CPU_NAME="generic"))
    assert out == "host generic ''"


def test_numba_code_compiled_before_the_import_keeps_the_host_target(tmp_path):
    """numba's code generator is made once per process: started by the caller's own code,
    its CPU cannot change, so the kernels are compiled for the host."""
    import llvmlite.binding as ll

    script = "from numba import njit; njit(lambda x: x + 1)(1); " + CODEGEN
    out = _run(["-c", script], _clean_env(tmp_path))
    assert out.split()[:2] == ["host", ll.get_host_cpu_name()]


@pytest.mark.skipif(_bundle_loads_here() is not None, reason=str(_bundle_loads_here()))
def test_the_main_job_with_an_empty_cache_compiles_nothing(tmp_path):
    """The README's main job, in a fresh process with an empty numba cache, loads every
    kernel from the shipped ones (numba starts no compilation) and writes the mesh that
    this process's own kernels make; a second run loads them from numba's cache."""
    import hepsmooth as hs

    script = (
        "import sys; from hepsmooth.mesh.warmup import watch_compiles; n = []; "
        "watch_compiles(lambda: n.append(1)); from hepsmooth.cli import main; "
        "code = main(['smooth', sys.argv[1], sys.argv[2], '--quiet']); print(len(n), code)"
    )
    out = tmp_path / "out.vtu"
    env = _clean_env(tmp_path)
    first = _run(["-c", script, str(SAMPLE), str(out)], env)
    assert first.splitlines()[-1] == "0 0"
    expected = hs.smooth_mesh(hs.read(SAMPLE))
    np.testing.assert_array_equal(hs.read(out).points, expected.points)
    second = _run(["-c", script, str(SAMPLE), str(out)], env)
    assert second.splitlines()[-1] == first.splitlines()[-1]


@pytest.mark.skipif(_bundle_loads_here() is not None, reason=str(_bundle_loads_here()))
def test_seeding_fills_missing_and_unusable_entries_only(tmp_path):
    """The import seeds every shipped function into an empty cache; a later import
    replaces an index numba cannot use (damaged here) with its data, and nothing with the
    bundle switched off or for the host target."""
    env = _clean_env(tmp_path)
    count = "import hepsmooth.kernels.jit as j; print(j.seed_shipped_kernels())"
    assert _run(["-c", count], env) == "0"  # seeded at import: nothing left to do
    indexes = sorted(Path(env["NUMBA_CACHE_DIR"]).rglob("*.nbi"))
    assert len(indexes) == sum(len(f) for f in MANIFEST["functions"].values())
    index = indexes[0]
    shipped = index.read_bytes()
    data = sorted(index.parent.glob(index.name[: -len(".nbi")] + ".*.nbc"))
    assert data
    for d in data:
        d.unlink()
    index.write_bytes(shipped[: len(shipped) // 2])
    for off in ({bundle.SEED_ENV: "0"}, {bundle.TARGET_ENV: "host"}):
        _run(["-c", "import hepsmooth.kernels.jit"], {**env, **off})
        assert index.read_bytes() == shipped[: len(shipped) // 2], off
    _run(["-c", "import hepsmooth.kernels.jit"], env)
    assert index.read_bytes() == shipped and all(d.exists() for d in data)


def test_a_kernel_is_cached_under_every_kernel_source_and_other_code_is_not(tmp_path):
    """A kernel's cache stamp pairs numba's (its own file's SHA-256) with the digest of all
    kernel sources, so a change to a file it inlines recompiles it; numba code elsewhere
    keeps numba's plain stamp."""
    import hashlib

    (tmp_path / "user_code.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef inc(x):\n    return x + 1\n"
    )
    script = (
        "import pickle, sys, numpy as np\n"
        "from hepsmooth.kernels.mesh.sequential import heap_build\n"
        "heap_build(np.empty(3, np.int64), np.empty(3, np.int64), np.ones(3))\n"
        "sys.path.insert(0, sys.argv[1]); import user_code; user_code.inc(1)\n"
        "for pattern in ('mesh_*/sequential.heap_build-*.nbi', '*/user_code.inc-*.nbi'):\n"
        "    [path] = __import__('pathlib').Path(sys.argv[2]).glob(pattern)\n"
        "    f = open(path, 'rb'); pickle.load(f); print(repr(pickle.loads(f.read())[0]))\n"
    )
    env = _clean_env(tmp_path, **{bundle.SEED_ENV: "0"})
    kernel, user = _run(["-c", script, str(tmp_path), env["NUMBA_CACHE_DIR"]], env).splitlines()
    source = (bundle.KERNELS / "mesh" / "sequential.py").read_bytes()
    assert kernel == repr((hashlib.sha256(source).digest(), bundle.source_digest()))
    assert user == repr(hashlib.sha256((tmp_path / "user_code.py").read_bytes()).digest())


@pytest.mark.skipif(not _portable_here(), reason=f"this CPU lacks {bundle.PORTABLE_CPU}")
def test_after_hepsmooth_warmup_the_machine_uses_its_host_kernels(tmp_path):
    """``hepsmooth warmup`` (its default ``--target host``; the compilation itself replaced
    by nothing here) leaves the host marker in numba's cache; later processes then compile
    for the host, unless ``HEPSMOOTH_KERNEL_TARGET=portable``. Without the marker: the
    portable target."""
    import llvmlite.binding as ll

    env = _clean_env(tmp_path)
    assert _run(["-c", CODEGEN], env).split()[0] == bundle.PORTABLE_CPU
    script = (
        "import hepsmooth.mesh.warmup as w; w.warm_up = lambda report=None: 0.0\n"
        "from hepsmooth.cli import main; raise SystemExit(main(['warmup', '--quiet']))"
    )
    assert _run(["-c", script], env).startswith("kernels for host compiled or loaded in")
    assert _run(["-c", CODEGEN], env).split()[:2] == ["host", ll.get_host_cpu_name()]
    portable = {**env, bundle.TARGET_ENV: "portable"}
    assert _run(["-c", CODEGEN], portable).split()[0] == bundle.PORTABLE_CPU
    markers = list(Path(env["NUMBA_CACHE_DIR"]).rglob("hepsmooth-host-kernels-*"))
    assert len(markers) == 1
    markers[0].unlink()
    assert _run(["-c", CODEGEN], env).split()[0] == bundle.PORTABLE_CPU
