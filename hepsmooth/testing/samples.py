"""Sample inputs for tests, benchmarks and users' own checks: element batches and meshes.

Every generator is seeded (``numpy.random.default_rng``) and returns float64 unless
asked otherwise. Element batches are ``(N, n+1, 3)`` n-gonal pyramids (``(N, n+2, 3)``
bipyramids where a generator takes ``family="bipyramid"``); meshes are
:class:`hepsmooth.Mesh` objects (see also :func:`hepsmooth.honeycomb` and
:func:`hepsmooth.mesh.generate.distort_interior`).
"""

from __future__ import annotations

import itertools

import numpy as np

from ..elements.cells import CELL_TYPES
from ..elements.families import family_keyword
from ..elements.pyramids import regular_bipyramid, regular_pyramid
from ..elements.quality import valid
from ..mesh.model import CellBlock, Mesh

_CHUNK = 1 << 20


def noisy_pyramids(
    n_elements: int, noise: float = 0.2, n: int = 6, seed: int = 0, dtype=np.float64
) -> np.ndarray:
    """Regular n-gonal pyramids (circumradius 1, height 1) plus Gaussian node noise.

    ``noise`` is the standard deviation in units of the circumradius. Generated in
    chunks directly into the result, so that 10^7 float32 elements need no float64
    temporary of the full size; the first ``m`` elements do not depend on
    ``n_elements`` or ``dtype`` (up to rounding to float32).
    """
    rng = np.random.default_rng(seed)
    X = np.empty((n_elements, n + 1, 3), dtype=dtype)
    base = regular_pyramid(n)
    for start in range(0, n_elements, _CHUNK):
        stop = min(start + _CHUNK, n_elements)
        X[start:stop] = base + noise * rng.standard_normal((stop - start, n + 1, 3))
    return X


def random_convex(n_elements: int, n: int = 6, seed: int = 0) -> np.ndarray:
    """Random convex elements: a strictly convex planar base (counter-clockwise), apex above.

    Bases are drawn as sorted random angles with random radii and kept only
    when every turn is to the left, so the pyramid over them is convex.
    """
    rng = np.random.default_rng(seed)
    bases = np.zeros((0, n, 2))
    while len(bases) < n_elements:
        t = np.sort(rng.uniform(0, 2 * np.pi, (4 * n_elements, n)), axis=1)
        r = rng.uniform(0.7, 1.3, (4 * n_elements, n))
        b = np.stack([r * np.cos(t), r * np.sin(t)], axis=-1)
        e = np.roll(b, -1, axis=1) - b
        turn = (
            e[..., 0] * np.roll(e, -1, axis=1)[..., 1] - e[..., 1] * np.roll(e, -1, axis=1)[..., 0]
        )
        bases = np.concatenate([bases, b[np.all(turn > 1e-3, axis=1)]])
    out = np.zeros((n_elements, n + 1, 3))
    out[:, :n, :2] = bases[:n_elements]
    out[:, n, :2] = rng.uniform(-0.2, 0.2, (n_elements, 2))
    out[:, n, 2] = rng.uniform(0.3, 2.0, n_elements)
    return out


def _regular(n: int, family: str) -> np.ndarray:
    if family not in ("pyramid", "bipyramid"):
        raise ValueError(f'family must be "pyramid" or "bipyramid", got {family!r}')
    return regular_pyramid(n) if family == "pyramid" else regular_bipyramid(n)


@family_keyword
def mixed_elements(
    n: int, N: int, seed: int, dtype=np.float64, family: str = "pyramid"
) -> np.ndarray:
    """``N`` elements: 3/4 a perturbed regular pyramid (noise 0.2), 1/4 fully random.

    Moved off the origin and scaled so that translation/scale handling is exercised.
    ``family="bipyramid"``: the same for bipyramids (``regular_bipyramid(n)``, ``n + 2``
    nodes).
    """
    rng = np.random.default_rng(seed)
    m = N - N // 4
    regular = _regular(n, family)
    pert = regular + 0.2 * rng.standard_normal((m, *regular.shape))
    wild = rng.uniform(-1.0, 1.0, (N - m, *regular.shape))
    X = np.concatenate([pert, wild]) * 2.5 + np.array([3.0, -1.0, 2.0])
    return X.astype(dtype)


def noisy_bipyramids(
    n_elements: int, noise: float = 0.2, n: int = 4, seed: int = 0, dtype=np.float64
) -> np.ndarray:
    """Regular n-gonal bipyramids (circumradius 1, apexes at heights ±1) plus Gaussian node
    noise of standard deviation ``noise`` × circumradius, shape ``(N, n+2, 3)``."""
    rng = np.random.default_rng(seed)
    X = regular_bipyramid(n) + noise * rng.standard_normal((n_elements, n + 2, 3))
    return X.astype(dtype)


@family_keyword
def random_valid(
    n_elements: int, n: int = 6, family: str = "pyramid", seed: int = 0
) -> np.ndarray:
    """Random valid elements (every BDAMe tet positive), star-shaped, often badly shaped.

    The regularization study's model (docs/regularization.md): base nodes at sorted uniform
    random angles, radii U(0.5, 1.5), z ~ N(0, 0.05); the apex at xy ~ N(0, 0.3), height
    U(0.3, 2); a bipyramid's bottom apex likewise at depth U(0.3, 2) below. Draws are
    kept only if :func:`hepsmooth.valid` (``family``); shape ``(N, n+1, 3)`` or
    ``(N, n+2, 3)``.
    """
    apexes = _regular(n, family).shape[0] - n
    rng = np.random.default_rng(seed)
    parts, found = [], 0
    while found < n_elements:
        m = 2 * (n_elements - found) + 16
        X = np.zeros((m, n + apexes, 3))
        t = np.sort(rng.uniform(0.0, 2.0 * np.pi, (m, n)), axis=1)
        r = rng.uniform(0.5, 1.5, (m, n))
        X[:, :n, 0], X[:, :n, 1] = r * np.cos(t), r * np.sin(t)
        X[:, :n, 2] = rng.normal(0.0, 0.05, (m, n))
        for j, side in zip(range(n, n + apexes), (1.0, -1.0), strict=False):
            X[:, j, :2] = rng.normal(0.0, 0.3, (m, 2))
            X[:, j, 2] = side * rng.uniform(0.3, 2.0, m)
        X = X[valid(X, family=family)]
        parts.append(X)
        found += len(X)
    return np.concatenate(parts)[:n_elements]


# --- a layered block of tets, pyramids, wedges and hexahedra ------------------------------
#
# ``n × n × nz`` unit cubes; each z layer is cut into one kind of cells. Faces between
# layers conform: every split cube face is cut along its diagonal from the corner with
# the smallest ``x + y + z`` to the largest (the Freudenthal rule), which is how Kuhn
# tets, the wedges (cut through the xy diagonal) and the transition cubes (a pyramid on
# the bottom quad + tets to the cube center) all meet their neighbours.

# Local cube corners in VTK hexahedron order, as (x, y, z) bits.
CORNERS = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
)
_BIT = {tuple(c): i for i, c in enumerate(CORNERS)}


def _kuhn_tets() -> list[tuple[int, ...]]:
    """The six tets of a cube along its 0 -> 6 diagonal (positive orientation fixed later)."""
    tets = []
    for perm in itertools.permutations(range(3)):
        p = np.zeros(3, dtype=int)
        path = [_BIT[tuple(p)]]
        for axis in perm:
            p[axis] = 1
            path.append(_BIT[tuple(p)])
        tets.append(tuple(path))
    return tets


def _transition_cells() -> tuple[tuple[int, ...], list[tuple[int, ...]]]:
    """A cube (center = local node 8) as a pyramid on its bottom quad + 10 tets."""
    faces = [f for f in CELL_TYPES["hexahedron"].faces if set(f) != {0, 1, 2, 3}]
    tets = []
    for f in faces:
        low = int(np.argmin([CORNERS[i].sum() for i in f]))
        l, a, h, b = (f[(low + j) % 4] for j in range(4))
        for tri in ((l, a, h), (l, h, b)):  # outward triangles
            tets.append((tri[0], tri[2], tri[1], 8))
    return (0, 1, 2, 3, 8), tets


LAYER_KINDS = ("hexahedron", "transition", "tetra", "wedge")


def _signed_volume(points: np.ndarray, block: CellBlock) -> np.ndarray:
    return Mesh(points, [block]).cell_volumes()


def _orient(points: np.ndarray, name: str, cells: np.ndarray) -> np.ndarray:
    """Flip the negatively oriented cells of one type (the cut rules fix shapes, not order)."""
    flip = {"tetra": [0, 2, 1, 3], "pyramid": [0, 3, 2, 1, 4], "wedge": [0, 2, 1, 3, 5, 4]}
    vol = _signed_volume(points, CellBlock(name, cells))
    cells = cells.copy()
    if name in flip:
        cells[vol < 0] = cells[vol < 0][:, flip[name]]
    return cells


def layered_block(n: int = 4, layers: tuple[str, ...] = LAYER_KINDS) -> Mesh:
    """``n × n × len(layers)`` unit cubes; layer ``k`` (from z = 0) cut as ``layers[k]``.

    Kinds: ``"hexahedron"``, ``"wedge"`` (two per cube), ``"tetra"`` (six Kuhn tets),
    ``"transition"`` (a pyramid on the bottom quad and ten tets to a new center node:
    put it between a hexahedron layer below and a tetra layer above).
    """
    nz = len(layers)
    g = np.stack(np.meshgrid(*(np.arange(m + 1) for m in (n, n, nz)), indexing="ij"), -1)
    points = g.reshape(-1, 3).astype(float)
    idx = np.arange(len(points)).reshape(n + 1, n + 1, nz + 1)
    cells: dict[str, list[np.ndarray]] = {}
    pyramid, trans_tets = _transition_cells()
    for k, kind in enumerate(layers):
        i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
        cube = np.stack([idx[i + c[0], j + c[1], k + c[2]] for c in CORNERS], axis=1)
        if kind == "hexahedron":
            cells.setdefault("hexahedron", []).append(cube)
        elif kind == "wedge":
            for w in ((0, 1, 2, 4, 5, 6), (0, 2, 3, 4, 6, 7)):
                cells.setdefault("wedge", []).append(cube[:, w])
        elif kind == "tetra":
            for t in _kuhn_tets():
                cells.setdefault("tetra", []).append(cube[:, t])
        elif kind == "transition":
            center = len(points) + np.arange(len(cube))
            points = np.vstack([points, points[cube].mean(axis=1)])
            ext = np.column_stack([cube, center])
            cells.setdefault("pyramid", []).append(ext[:, pyramid])
            for t in trans_tets:
                cells.setdefault("tetra", []).append(ext[:, t])
        else:
            raise ValueError(kind)
    blocks = [
        CellBlock(name, _orient(points, name, np.concatenate(parts)))
        for name, parts in cells.items()
    ]
    return Mesh(points, blocks)
