"""OpenFOAM's file format (``FoamFile``): headers, label/scalar/vector lists, dictionary lists.

The small vectorised reader and writer that :mod:`hepsmooth.io.openfoam` builds on. A file
is a ``FoamFile { ... }`` header and then its content; list payloads are either ASCII
(``N ( ... )``) or, with ``format binary``, ``N (`` followed by ``N`` raw items and ``)``.
``.gz`` files are read and written through gzip. Every list is parsed by NumPy in one
call (``np.fromstring`` for text, ``np.frombuffer`` for binary): no Python loop per item.
Problems raise ``ValueError`` with a message that the caller prefixes with the file.
"""

from __future__ import annotations

import gzip
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_SKIP = re.compile(rb"(?:\s+|//[^\n]*|/\*.*?\*/)*", re.S)
_INT = re.compile(rb"-?\d+")
_WORD = re.compile(rb"[^\s;{}()]+")
#: The longest uniform list (``N{value}``) expanded: a corrupt count must not allocate GBs.
UNIFORM_LIMIT = 1 << 28
_ENTRY = re.compile(rb'(\w+)\s+("[^"]*"|[^;]*);')

#: The banner OpenFOAM puts above its headers (cosmetic; readers skip comments).
BANNER = (
    "/*--------------------------------*- C++ -*----------------------------------*\\\n"
    "  =========                 |\n"
    "  \\\\      /  F ield         | OpenFOAM: written by hepsmooth\n"
    "   \\\\    /   O peration     |\n"
    "    \\\\  /    A nd           |\n"
    "     \\\\/     M anipulation  |\n"
    "\\*---------------------------------------------------------------------------*/\n"
)
FOOTER = "\n// ************************************************************************* //\n"


def load(path: Path) -> bytes:
    """The bytes of ``path``, gunzipped for a ``.gz`` name."""
    if path.name.endswith(".gz"):
        try:
            with gzip.open(path, "rb") as fh:
                return fh.read()
        except (OSError, EOFError) as exc:
            raise ValueError(f"not a complete gzip file ({exc})") from None
    return path.read_bytes()


@dataclass
class FoamFile:
    """A parsed header and the position where the content starts."""

    data: bytes
    header: dict[str, str]
    start: int

    @property
    def binary(self) -> bool:
        return self.header.get("format", "ascii") == "binary"

    def arch(self) -> tuple[str, int, int]:
        """``(byte order '<' or '>', label bytes, scalar bytes)`` from ``arch``."""
        arch = self.header.get("arch", "")
        order = ">" if "MSB" in arch else "<"
        label = re.search(r"label\s*=\s*(\d+)", arch)
        scalar = re.search(r"scalar\s*=\s*(\d+)", arch)
        return (
            order,
            int(label.group(1)) // 8 if label else 4,
            int(scalar.group(1)) // 8 if scalar else 8,
        )

    def label_dtype(self) -> np.dtype:
        order, label, _ = self.arch()
        return np.dtype(f"{order}i{label}")

    def scalar_dtype(self) -> np.dtype:
        order, _, scalar = self.arch()
        return np.dtype(f"{order}f{scalar}")


def skip(data: bytes, pos: int) -> int:
    """``pos`` moved past whitespace and comments."""
    m = _SKIP.match(data, pos)
    return m.end() if m else pos


def parse_header(data: bytes) -> FoamFile:
    """The ``FoamFile`` header of ``data`` (``ValueError`` without one)."""
    pos = skip(data, 0)
    if not data.startswith(b"FoamFile", pos):
        raise ValueError("no FoamFile header (not an OpenFOAM file)")
    open_ = data.find(b"{", pos)
    close = data.find(b"}", open_)
    if open_ < 0 or close < 0:
        raise ValueError("the FoamFile header is not closed")
    header = {
        k.decode(): v.strip().strip(b'"').decode(errors="replace")
        for k, v in _ENTRY.findall(data[open_ + 1 : close])
    }
    return FoamFile(data, header, skip(data, close + 1))


def read_file(path: Path) -> FoamFile:
    return parse_header(load(path))


def _count(data: bytes, pos: int, what: str) -> tuple[int, int]:
    pos = skip(data, pos)
    m = _INT.match(data, pos)
    if not m:
        near = data[pos : pos + 20].decode(errors="replace").split("\n")[0]
        raise ValueError(f"expected the number of {what}, found {near!r}" if near else
                         f"expected the number of {what}, found the end of the file")  # fmt: skip
    n = int(m.group())
    if n < 0:
        raise ValueError(f"negative number of {what}: {n}")
    return n, skip(data, m.end())


def _ascii_numbers(text: bytes, dtype: type, what: str) -> np.ndarray:
    try:
        return np.fromstring(text, dtype=dtype, sep=" ")  # one C call for the whole list
    except ValueError:
        raise ValueError(f"the {what} are not all numbers (corrupt or truncated)") from None


def read_list(
    f: FoamFile, pos: int, kind: str, what: str, width: int = 1
) -> tuple[np.ndarray, int]:
    """A list at ``pos``: ``kind`` ``"label"``, ``"scalar"`` or ``"bool"``, ``width``
    components per item (3 for vectors, ASCII ``(x y z)``). Returns ``(array, end)``:
    ``(N,)`` or ``(N, width)``, int64 or float64 (float32 for 4-byte binary scalars)."""
    data = f.data
    n, pos = _count(data, pos, what)
    shape = (n, width) if width > 1 else (n,)
    if pos >= len(data):
        raise ValueError(f"the file ends before its {n} {what} (truncated)")
    if data[pos : pos + 1] == b"{":  # uniform list: N{value}
        if n > UNIFORM_LIMIT:
            raise ValueError(f"a uniform list of {n} {what} (more than {UNIFORM_LIMIT})")
        end = data.find(b"}", pos)
        if end < 0:
            raise ValueError(f"unclosed uniform list of {what}")
        value = _ascii_numbers(data[pos + 1 : end].translate(None, b"()"), np.float64, what)
        if len(value) != width:
            raise ValueError(f"bad uniform value for {what}")
        out = np.broadcast_to(value, (n, width)).reshape(shape)
        return out.astype(np.int64 if kind != "scalar" else np.float64), end + 1
    if data[pos : pos + 1] != b"(":
        raise ValueError(f"expected '(' after the number of {what} ({n})")
    if f.binary and n:
        if kind == "label":
            dtype = f.label_dtype()
        elif kind == "bool":
            dtype = np.dtype("u1")
        else:
            dtype = f.scalar_dtype()
        size = n * width * dtype.itemsize
        body = data[pos + 1 : pos + 1 + size]
        if len(body) < size:
            raise ValueError(
                f"the file ends inside its {n} {what} ({len(body)} of {size} bytes; truncated)"
            )
        end = skip(data, pos + 1 + size)
        if data[end : end + 1] != b")":
            raise ValueError(f"no ')' after the {n} {what} (wrong label or scalar size?)")
        out = np.frombuffer(body, dtype=dtype).reshape(shape)
        if kind == "scalar":
            native = np.float32 if dtype.itemsize == 4 else np.float64
            return out.astype(native), end + 1
        return out.astype(np.int64), end + 1
    if width > 1:  # ((x y z) (x y z) ...)
        close = re.compile(rb"\)\s*\)").search(data, pos + 1) if n else None
        stop = close.start() + 1 if close else data.find(b")", pos + 1)
        end = close.end() if close else stop + 1
    else:
        stop = data.find(b")", pos + 1)
        end = stop + 1
    if stop < 0:
        raise ValueError(f"the list of {n} {what} is not closed (truncated)")
    dtype = np.float64 if kind == "scalar" else np.int64
    body = data[pos + 1 : stop]
    if width > 1:
        body = body.translate(None, b"()")
    out = _ascii_numbers(body, dtype, what)
    if len(out) != n * width:
        raise ValueError(f"has {len(out) // width} {what} where it says {n} (truncated?)")
    return out.reshape(shape), end


def read_face_list(f: FoamFile, pos: int) -> tuple[np.ndarray, np.ndarray, int]:
    """``faceList`` (ASCII ``k(a b c ...)``) or ``faceCompactList`` (two label lists):
    ``(offsets (F+1,), nodes, end)``."""
    if f.header.get("class") == "faceCompactList":
        offsets, pos = read_list(f, pos, "label", "face offsets")
        nodes, pos = read_list(f, pos, "label", "face nodes")
        if not len(offsets):
            offsets = np.zeros(1, dtype=np.int64)
        if offsets[0] != 0 or (np.diff(offsets) < 0).any():
            raise ValueError("the face offsets are not increasing from 0")
        if offsets[-1] != len(nodes):
            raise ValueError(
                f"the face offsets end at {offsets[-1]} but there are {len(nodes)} face nodes"
                " (truncated?)"
            )
        return offsets, nodes, pos
    if f.binary:
        raise ValueError("a binary faceList (not faceCompactList) is not supported")
    data = f.data
    n, pos = _count(data, pos, "faces")
    if data[pos : pos + 1] != b"(":
        raise ValueError(f"expected '(' after the number of faces ({n})")
    close = re.compile(rb"\)\s*\)").search(data, pos + 1) if n else None
    stop = close.start() + 1 if close else data.find(b")", pos + 1)
    if stop < 0 or (n and close is None):
        raise ValueError(f"the list of {n} faces is not closed (truncated)")
    body = data[pos + 1 : stop].replace(b"(", b" ").replace(b")", b" -1 ")
    tokens = _ascii_numbers(body, np.int64, "face entries")
    ends = np.flatnonzero(tokens == -1)
    if len(ends) != n:
        raise ValueError(f"has {len(ends)} faces where it says {n} (truncated?)")
    starts = np.concatenate([[0], ends[:-1] + 1]).astype(np.int64)
    sizes = tokens[starts] if n else np.zeros(0, dtype=np.int64)
    if n and (sizes != ends - starts - 1).any():
        bad = int(np.flatnonzero(sizes != ends - starts - 1)[0])
        raise ValueError(
            f"face {bad} says {sizes[bad]} nodes but lists {ends[bad] - starts[bad] - 1}"
        )
    keep = np.ones(len(tokens), dtype=bool)
    keep[ends] = False
    keep[starts] = False
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    return offsets, tokens[keep], close.end() if close else stop + 1


def read_word(data: bytes, pos: int) -> tuple[str, int]:
    pos = skip(data, pos)
    m = _WORD.match(data, pos)
    if not m:
        raise ValueError(f"expected a name at byte {pos}")
    return m.group().decode(errors="replace").strip('"'), skip(data, m.end())


def read_dict_list(f: FoamFile, what: str) -> list[tuple[str, dict[str, object], bytes]]:
    """A list of named dictionaries (``boundary``, ``cellZones``, ...): ``[(name, entries,
    raw text), ...]``; entries are text, or arrays for ``List<label>``/``List<bool>`` values
    (binary or ASCII)."""
    data = f.data
    n, pos = _count(data, f.start, what)
    if data[pos : pos + 1] != b"(":
        raise ValueError(f"expected '(' after the number of {what} ({n})")
    pos = skip(data, pos + 1)
    out = []
    for _ in range(n):
        begin = pos
        name, pos = read_word(data, pos)
        if data[pos : pos + 1] != b"{":
            raise ValueError(f"expected '{{' after {what[:-1]} {name!r}")
        pos = skip(data, pos + 1)
        entries: dict[str, object] = {}
        while True:
            if pos >= len(data):
                raise ValueError(f"{what[:-1]} {name!r} is not closed (truncated)")
            if data[pos : pos + 1] == b"}":
                pos += 1
                break
            key, pos = read_word(data, pos)
            if data.startswith(b"List<", pos) or _INT.match(data, pos):
                kind = "label"
                if data.startswith(b"List<", pos):
                    kind_word, pos = read_word(data, pos)
                    kind = "bool" if "bool" in kind_word else "label"
                    if "word" in kind_word:
                        kind = "word"
                if kind == "word" or not _INT.match(data, pos):
                    stop = data.find(b";", pos)
                    entries[key] = data[pos:stop].decode(errors="replace").strip()
                    pos = skip(data, stop + 1)
                    continue
                after = skip(data, _INT.match(data, pos).end())
                if data[after : after + 1] not in (b"(", b"{"):  # a plain number
                    stop = data.find(b";", pos)
                    entries[key] = data[pos:stop].decode().strip()
                    pos = skip(data, stop + 1)
                    continue
                try:
                    values, end = read_list(f, pos, kind, f"{key} of {name}")
                except ValueError:
                    if f.binary:
                        raise
                    stop = data.find(b";", pos)  # a list of words: inGroups 1(wall);
                    if stop < 0:
                        raise
                    entries[key] = data[pos:stop].decode(errors="replace").strip()
                    pos = skip(data, stop + 1)
                    continue
                entries[key], pos = values, end
                pos = skip(data, pos)
                if data[pos : pos + 1] == b";":
                    pos = skip(data, pos + 1)
            else:
                stop = data.find(b";", pos)
                if stop < 0:
                    raise ValueError(f"{what[:-1]} {name!r}: entry {key!r} has no ';'")
                entries[key] = data[pos:stop].decode(errors="replace").strip()
                pos = skip(data, stop + 1)
        out.append((name, entries, data[begin:pos]))
        pos = skip(data, pos)
    if data[pos : pos + 1] != b")":
        raise ValueError(f"the list of {n} {what} is not closed (truncated?)")
    return out


# --- writing ---------------------------------------------------------------------------


def header(cls: str, obj: str, binary: bool, label_bytes: int = 4, scalar_bytes: int = 8,
           note: str | None = None, location: str = "constant/polyMesh") -> bytes:  # fmt: skip
    lines = [
        "FoamFile",
        "{",
        "    version     2.0;",
        f"    format      {'binary' if binary else 'ascii'};",
        f'    arch        "LSB;label={8 * label_bytes};scalar={8 * scalar_bytes}";',
        f"    class       {cls};",
    ]
    if note:
        lines.append(f'    note        "{note}";')
    lines += [f'    location    "{location}";', f"    object      {obj};", "}"]
    return (BANNER + "\n".join(lines) + "\n" + "// " + "* " * 37 + "//\n\n").encode()


def ascii_ints(values: np.ndarray, after: np.ndarray | None = None) -> bytes:
    """Non-negative integers as decimal text, each followed by its separator bytes
    ``after (N, 2)`` uint8 (0 = none; default one newline), vectorised: a digit table
    ``(N, width + 2)`` filled column by column, then the leading zeros dropped."""
    v = np.asarray(values, dtype=np.int64).ravel()
    n = len(v)
    if after is None:
        after = np.zeros((n, 2), dtype=np.uint8)
        after[:, 0] = ord("\n")
    if not n:
        return b""
    if v.min() < 0:
        raise ValueError("negative label")
    top = int(v.max())
    width = len(str(top))
    rest = v.astype(np.uint32 if top < 2**32 else np.uint64)
    table = np.empty((n, width + 2), dtype=np.uint8)
    for col in range(width - 1, -1, -1):
        quotient = rest // 10
        table[:, col] = rest - quotient * 10
        rest = quotient
    table[:, :width] += ord("0")
    table[:, width:] = after
    digits = np.searchsorted(10 ** np.arange(1, width, dtype=np.int64), v, side="right") + 1
    keep = np.empty((n, width + 2), dtype=bool)
    keep[:, :width] = np.arange(width) >= (width - digits)[:, None]
    keep[:, width:] = after > 0
    return table[keep].tobytes()


def label_list(values: np.ndarray, binary: bool, label_bytes: int = 4) -> bytes:
    v = np.asarray(values, dtype=np.int64)
    if binary:
        body = v.astype(f"<i{label_bytes}").tobytes() if len(v) else b""
        return f"{len(v)}\n(".encode() + body + b")\n"
    return f"{len(v)}\n(\n".encode() + ascii_ints(v) + b")\n"


def vector_list(points: np.ndarray, binary: bool, scalar_bytes: int = 8) -> bytes:
    if binary:
        body = np.ascontiguousarray(points, dtype=f"<f{scalar_bytes}").tobytes()
        return f"{len(points)}\n(".encode() + body + b")\n"
    rows = np.asarray(points, dtype=np.float64 if scalar_bytes == 8 else np.float32).tolist()
    text = "\n".join(f"({x!r} {y!r} {z!r})" for x, y, z in rows)  # shortest exact repr
    return f"{len(points)}\n(\n{text}\n)\n".encode()


def face_list(offsets: np.ndarray, nodes: np.ndarray, binary: bool, label_bytes: int = 4) -> bytes:
    """``faceCompactList`` payload in binary, ``faceList`` (``k(a b c)``) in ASCII."""
    if binary:
        return (
            label_list(offsets, True, label_bytes) + b"\n" + label_list(nodes, True, label_bytes)
        )
    sizes = np.diff(offsets)
    n = len(sizes)
    # every face as its size then its nodes: k ( a b c ) newline
    total = n + len(nodes)
    heads = offsets[:-1] + np.arange(n)
    values = np.empty(total, dtype=np.int64)
    is_head = np.zeros(total, dtype=bool)
    is_head[heads] = True
    values[heads] = sizes
    values[~is_head] = nodes
    after = np.zeros((total, 2), dtype=np.uint8)
    after[:, 0] = ord(" ")
    after[heads, 0] = ord("(")
    last = heads + sizes
    after[last, 0] = ord(")")
    after[last, 1] = ord("\n")
    return f"{n}\n(\n".encode() + ascii_ints(values, after) + b")\n"
