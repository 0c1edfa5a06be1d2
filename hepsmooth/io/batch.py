"""``.npy`` / ``.npz`` element batches: ``(N, n+1, 3)`` arrays of pyramid-family elements."""

from __future__ import annotations

import tokenize
import zipfile
from pathlib import Path

import numpy as np

from ..elements.pyramids import MAX_BASE, MIN_BASE
from .errors import MeshFileError

NPZ_KEY = "elements"


def check_batch(X: np.ndarray, where: str) -> np.ndarray:
    """``X`` as an ``(N, n+1, 3)`` float array (float32/float64 kept, integers to float64)."""
    X = np.asarray(X)
    if X.dtype.kind in "iu":
        X = X.astype(np.float64)
    if X.dtype.kind == "f" and not X.dtype.isnative:  # a big-endian file: same precision
        X = X.astype(X.dtype.newbyteorder("="))
    if X.dtype not in (np.float32, np.float64):
        raise MeshFileError(f"{where}: elements must be a float array, got dtype {X.dtype}")
    if X.ndim != 3 or X.shape[2] != 3 or not MIN_BASE + 1 <= X.shape[1] <= MAX_BASE + 1:
        raise MeshFileError(
            f"{where}: elements must have shape (N, n+1, 3) with {MIN_BASE + 1} <= n+1 <= "
            f"{MAX_BASE + 1} (e.g. (N, 7, 3) heptahedra), got {X.shape}"
        )
    return X


def _load(path: Path) -> np.ndarray:
    data = np.load(path, allow_pickle=False)
    if isinstance(data, np.ndarray):
        return data
    with data:
        keys = list(data.keys())
        if NPZ_KEY in keys:
            return data[NPZ_KEY]
        if len(keys) == 1:
            return data[keys[0]]
    raise MeshFileError(
        f"cannot read {path}: expected an array {NPZ_KEY!r} or a single array, found {keys}"
    )


def read_batch(path: Path) -> np.ndarray:
    """Read an element batch; ``.npz``: the array ``"elements"`` or the only array."""
    try:
        X = _load(path)
    except MeshFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, SyntaxError,
            tokenize.TokenError) as exc:  # fmt: skip
        # NumPy takes any header it cannot parse for a pickle; say what the file is not. A
        # header cut inside its dict ends in the tokenizer (found by tests/io/test_bad_files).
        reason = "no NumPy array header" if "pickle" in str(exc) else str(exc)
        raise MeshFileError(f"cannot read {path}: not a valid NumPy file ({reason})") from exc
    return check_batch(X, f"cannot read {path}")


def write_batch(tmp: Path, target: Path, X: np.ndarray, options: object = None) -> None:
    """Save ``X`` into ``tmp``: ``.npy``, or ``.npz`` under the key ``"elements"``."""
    X = check_batch(X, f"cannot write {target}")
    # A file object keeps NumPy from appending its own extension to the temporary name.
    with open(tmp, "wb") as f:
        if target.suffix.lower() == ".npz":
            np.savez_compressed(f, **{NPZ_KEY: X})
        else:
            np.save(f, X)
