"""Build the shipped compiled kernels (``hepsmooth/kernels/_bundle``).

Runs the jobs below in a fresh process with an empty numba cache, compiling for the
portable target (``hepsmooth.kernels.bundle.PORTABLE_CPU``), then packs what numba cached
into ``kernels.tar.xz`` with a ``manifest.json`` naming the target, Python, numba, the
kernel sources' digest and every cached function. Rerun it after changing anything under
``hepsmooth/kernels/`` (``tests/test_kernel_bundle.py`` fails until then)::

    python -m tools.kernel_bundle

It must run on an x86-64 machine with AVX2 and the Python and numba the manifest should
name (the project's CI machines: Python 3.11). About a minute on 2 cores.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from hepsmooth.kernels import bundle

ROOT = Path(__file__).resolve().parents[1]
#: The README's first library example (element smoothing, float64).
LIBRARY_EXAMPLE = (
    "import numpy as np, hepsmooth as hs; "
    "H = hs.elements.regular_pyramid() + 0.2 * np.random.default_rng(0).standard_normal("
    "(10_000, 7, 3)); S, info = hs.smooth(H, return_info=True); hs.is_regular(S)"
)
#: What the shipped kernels cover: the README's main job (its first command) and its
#: first library example. Arguments after the program; ``{tmp}``: a scratch folder.
JOBS = (
    ("hepsmooth", "smooth", "data/honeycomb_distorted.vtu", "{tmp}/smoothed.vtu"),
    ("python", "-c", LIBRARY_EXAMPLE),
)


def _compile(cache: Path, tmp: Path) -> None:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), **{bundle.TARGET_ENV: "portable"})
    env.pop("NUMBA_CPU_NAME", None)
    env.pop("NUMBA_CPU_FEATURES", None)
    env[bundle.SEED_ENV] = "0"  # compile everything: no seeding from the old bundle
    for program, *args in JOBS:
        head = [sys.executable] + (["-m", "hepsmooth"] if program == "hepsmooth" else [])
        cmd = head + [a.format(tmp=tmp) for a in args]
        subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)


def _functions(cache: Path) -> dict[str, dict[str, list[str]]]:
    """``{source relative to kernels/: {index file: [data files]}}`` of the cache folder."""
    folders: dict[Path, list[Path]] = {}
    for source in sorted(bundle.KERNELS.rglob("*.py")):
        folders.setdefault(cache / _subpath(source), []).append(source)
    out: dict[str, dict[str, list[str]]] = {}
    for folder, sources in folders.items():
        for index in sorted(folder.glob("*.nbi")) if folder.is_dir() else ():
            module = index.name.split(".", 1)[0]
            source = next(s for s in sources if s.stem == module)
            data = sorted(p.name for p in folder.glob(index.name[: -len(".nbi")] + ".*.nbc"))
            rel = source.relative_to(bundle.KERNELS).as_posix()
            out.setdefault(rel, {})[index.name] = data
    return out


def build(out: Path = bundle.BUNDLE) -> dict:
    """Compile the jobs and write the bundle to ``out``; return its manifest."""
    if bundle.select_target() != bundle.PORTABLE_CPU:
        raise SystemExit(f"kernel_bundle: this machine cannot compile for {bundle.PORTABLE_CPU}")
    import numba

    with tempfile.TemporaryDirectory(prefix="hepsmooth-bundle-") as tmp:
        cache = Path(tmp) / "cache"
        _compile(cache, Path(tmp))
        functions = _functions(cache)
        out.mkdir(exist_ok=True)
        buf = io.BytesIO()
        with tarfile.open(fileobj=buf, mode="w:xz", preset=9) as tar:
            for rel, entries in functions.items():
                folder = cache / _subpath(bundle.KERNELS / rel)
                parent = Path(rel).parent
                for index, data in entries.items():
                    for name in (index, *data):
                        info = tar.gettarinfo(folder / name, (parent / name).as_posix())
                        info.mtime, info.uid, info.gid, info.uname, info.gname = 0, 0, 0, "", ""
                        with open(folder / name, "rb") as f:
                            tar.addfile(info, f)
    manifest = {
        "cpu": bundle.PORTABLE_CPU,
        "python": bundle.python_tag(),
        "numba": numba.__version__,
        "sources": bundle.source_digest(),
        "jobs": [" ".join(job) for job in JOBS],
        "functions": functions,
    }
    (out / bundle.ARCHIVE).write_bytes(buf.getvalue())
    (out / bundle.MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return manifest


def _subpath(source: Path) -> str:
    """numba's folder for ``source`` inside ``NUMBA_CACHE_DIR``."""
    from numba.core import caching

    return caching._CacheLocator.get_suitable_cache_subpath(str(source))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    manifest = build()
    n = sum(len(v) for v in manifest["functions"].values())
    size = (bundle.BUNDLE / bundle.ARCHIVE).stat().st_size
    print(f"kernel bundle: {n} functions, {size / 1e6:.2f} MB, for {manifest['cpu']}, "
          f"{manifest['python']}, numba {manifest['numba']}")  # fmt: skip


if __name__ == "__main__":
    main()
