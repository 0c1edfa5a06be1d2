"""Atomic output: write next to the target (a file or a directory), then rename over it."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path


def _umask() -> int:
    # os.umask can only be read by setting it; do it once, at import time.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _umask()


def probe_writable(directory: Path, path: Path, prefix: str = ".hepsmooth.") -> None:
    """Create and remove a temporary file in ``directory``, as the atomic writer will for
    ``path``: permission bits pass folders such as ``/proc`` where no file can be created,
    and the write would then fail only after all the work, naming the temporary file.

    Raises ``MeshFileError`` naming ``path`` and the reason.
    """
    from .errors import MeshFileError

    try:
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=".probe", dir=directory)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise MeshFileError(
            f"cannot write {path}: cannot create a file in {directory} ({reason})"
        ) from None
    os.close(fd)
    os.unlink(name)


@contextlib.contextmanager
def atomic_output(path: Path) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s directory; on success rename it to ``path``.

    The temporary name keeps ``path``'s extension (writers that choose the format
    by name see the right one). On any exception the temporary file is deleted
    and ``path`` is left as it was: a reader never sees a partial output.
    """
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: directory {directory} does not exist")
    suffix = "".join(path.suffixes[-2:]) if len(path.suffixes) > 1 else path.suffix
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=directory)
    except OSError as exc:  # name the user's path, not the temporary file's
        reason = exc.strerror or type(exc).__name__
        message = f"cannot write {path}: cannot create a file in {directory} ({reason})"
        raise type(exc)(message) from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if not tmp.exists() or tmp.stat().st_size == 0:
            raise OSError(f"cannot write {path}: the writer produced no output")
        # mkstemp creates the file private (0600); give it the usual permissions.
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_directory(path: Path) -> Iterator[Path]:
    """Yield a new temporary directory beside ``path``; on success it becomes ``path``.

    A directory cannot be renamed over a non-empty one, so an existing ``path`` is first
    renamed aside, the new one renamed in, and the old one deleted (restored if the second
    rename fails). On any exception the temporary directory is deleted and ``path`` is left
    as it was: no reader ever sees a half-written directory.
    """
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: directory {directory} does not exist")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory))
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        message = f"cannot write {path}: cannot create a directory in {directory} ({reason})"
        raise type(exc)(message) from None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_UMASK)
        if path.is_dir() and not path.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=directory))
            os.rmdir(old)
            os.rename(path, old)
            try:
                os.rename(tmp, path)
            except BaseException:
                os.rename(old, path)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
