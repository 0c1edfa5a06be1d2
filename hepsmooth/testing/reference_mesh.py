"""Plain-NumPy reference of one mesh-smoothing pass (the tests' oracle for ``hepsmooth.mesh``).

docs/spec.md §4, written from the spec and the cell tables (``hepsmooth.elements.cells``) only,
vectorized per cell type with ``np.add.at`` scatters and a full re-evaluation in
the invalid-cell reset (where the kernels gather over a node->cell CSR and
re-evaluate only the touched cells). Float64 throughout; clarity over speed.

``cells`` arguments are ``{type: (M, k) int array}`` of the supported types; a general
polyhedron is its own type, a :class:`PolyType` key with its one cell ``(1, k)``
(:func:`polyhedron_cells`). ``targets`` arguments are ``{type: (M, 3, 3)}``, the cells'
target maps ``W`` (docs/spec.md §4.11; None: the regular target): a cell is measured and
transformed at ``W^{-1} (x - x_0)`` (:func:`to_frame`), aiming at mean edge 1 there.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..elements.cells import CELL_TYPES, centroid_decomposition
from ..mesh.model import Mesh
from . import reference as ref


def mesh_cells(mesh: Mesh) -> dict:
    """The supported cells of ``mesh`` by type (``{type: (M, k)}``), general polyhedra too."""
    out: dict = {t: mesh.cells(t) for t in CELL_TYPES if t in mesh.cell_types}
    out.update(polyhedron_cells(mesh))
    return out


@dataclass(frozen=True, eq=False)
class PolyType:
    """One general polyhedron as a cell type of its own (docs/spec.md §4.6), from its faces.

    ``faces``: local node cycles, made outward here (walked backwards if the cell's signed
    volume over them is negative). Its tables follow the spec's rules, computed per cell
    with plain loops (the kernels' tables are built vectorised by ``mesh.polycells``).
    """

    num_nodes: int
    faces: tuple[tuple[int, ...], ...]
    measured_at_corners = False
    q_max = float(CELL_TYPES["hexahedron"].q_max)  # the cube's value: a cube scores 1

    @staticmethod
    def of(X: np.ndarray, faces: list[tuple[int, ...]]) -> PolyType:
        """The type of the cell with nodes ``X (k, 3)`` and local ``faces``, faces outward."""
        t = PolyType(len(X), tuple(faces))
        T = extended(X[None], t)[0][t.decomposition.tets]
        if np.linalg.det(T[:, 1:] - T[:, :1]).sum() < 0:  # listed inward: walk them back
            t = PolyType(len(X), tuple(tuple(reversed(f)) for f in faces))
        return t

    @cached_property
    def decomposition(self):
        return centroid_decomposition(self.num_nodes, self.faces)

    @cached_property
    def edges(self) -> np.ndarray:
        pairs = {
            tuple(sorted((f[i], f[(i + 1) % len(f)]))) for f in self.faces for i in range(len(f))
        }
        return np.array(sorted(pairs), dtype=np.int64)

    @cached_property
    def jacobian_corners(self) -> np.ndarray:
        """``(v, p, s, t)`` at every vertex with three edges: ``p``/``s`` its neighbours before
        and after it in the first face holding it, ``t`` the third."""
        rows = []
        for v in range(self.num_nodes):
            nb = {int(j) for e in self.edges if v in e for j in e} - {v}
            if len(nb) != 3:
                continue
            f = next(f for f in self.faces if v in f)
            i = f.index(v)
            p, s = f[i - 1], f[(i + 1) % len(f)]
            rows.append((v, p, s, (nb - {p, s}).pop()))
        return np.array(rows, dtype=np.int64).reshape(-1, 4)


def polyhedron_cells(mesh: Mesh) -> dict:
    """``{PolyType: (1, k)}`` for every polyhedron of ``mesh`` that is no table type."""
    from ..mesh.polytypes import local_faces, recognise_polyhedron

    out = {}
    for b in mesh.blocks:
        if b.type in CELL_TYPES or b.faces is None:
            continue
        for c in range(len(b)):
            faces = local_faces(b.cells, b.faces, c)
            if recognise_polyhedron(faces) is None:
                out[PolyType.of(mesh.points[b.cells[c]], list(faces))] = b.cells[c : c + 1]
    return out


def _type(name):
    return name if isinstance(name, PolyType) else CELL_TYPES[name]


def extended(X: np.ndarray, name: str) -> np.ndarray:
    """Cells ``X (M, k, 3)`` with their virtual nodes appended: ``(M, k + v, 3)``."""
    d = _type(name).decomposition
    pairs = zip(d.virtual, d.virtual_sizes, strict=True)
    virt = [X[:, row[:size]].mean(axis=1) for row, size in pairs if size]
    return np.concatenate([X, np.stack(virt, axis=1)], axis=1) if virt else X


def decomposition_quality(X: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(mean decomposition-tet mean ratio / q_max (M,), every tet positive (M,))`` of cells
    ``X (M, k, 3)``: the quality of tetra and the n >= 5 pyramids (docs/spec.md §2.3, §4.2),
    and the measure hepsmooth used for every type before corner quality."""
    T = extended(X, name)[:, _type(name).decomposition.tets]  # (M, nt, 4, 3)
    qt = ref.tet_mean_ratio(T.reshape(-1, 4, 3)).reshape(T.shape[:2])
    return qt.mean(axis=1) / _type(name).q_max, (qt > 0.0).all(axis=1)


def corner_mean_ratios(X: np.ndarray, name: str) -> np.ndarray:
    """Mean ratio ``3 det(S)^(2/3) / ||S||_F^2`` of ``S = J_k W_k^{-1}`` per corner, ``(M, C)``.

    ``J_k``: the corner's edge matrix (:func:`corner_determinants`), ``W_k`` the same corner
    of the regular cell (``CellType.corner_targets``, inverted here with ``np.linalg.inv``
    from the regular cell's coordinates). 0 where ``det J_k <= 0`` (docs/spec.md §4.2).
    """
    t = CELL_TYPES[name]
    C = t.jacobian_corners
    R = t.ideal(1.0)
    W = np.swapaxes(R[C[:, 1:]] - R[C[:, :1]], -1, -2)  # (C, 3, 3), columns = edges
    X = np.asarray(X, dtype=np.float64)
    J = np.swapaxes(X[:, C[:, 1:]] - X[:, C[:, :1]], -1, -2)
    S = J @ np.linalg.inv(W)  # (M, C, 3, 3)
    det = np.linalg.det(S)
    frob2 = (S * S).sum(axis=(-1, -2))
    positive = det > 0.0
    return np.where(positive, 3.0 * np.abs(det) ** (2.0 / 3.0) / np.where(frob2 > 0, frob2, 1), 0)


def quality(X: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(normalized quality (M,), valid (M,))`` of cells ``X (M, k, 3)`` (docs/spec.md §4).

    Valid: every decomposition tet and every Jacobian corner positive. Quality: the
    harmonic mean of :func:`corner_mean_ratios` (0 if one is 0) for types with Jacobian
    corners, else :func:`decomposition_quality`.
    """
    q, valid = decomposition_quality(X, name)
    valid &= (corner_determinants(X, name) > 0.0).all(axis=1)
    t = _type(name)
    if len(t.jacobian_corners) and getattr(t, "measured_at_corners", True):
        m = corner_mean_ratios(X, name)
        safe = np.where(m > 0.0, m, 1.0)
        q = np.where((m > 0.0).all(axis=1), m.shape[1] / (1.0 / safe).sum(axis=1), 0.0)
    return q, valid


def corner_determinants(X: np.ndarray, name: str) -> np.ndarray:
    """``det[x_a - x_c, x_b - x_c, x_d - x_c]`` of the type's ``jacobian_corners``, ``(M, C)``."""
    X = np.asarray(X, dtype=np.float64)
    C = _type(name).jacobian_corners
    if len(C) == 0:
        return np.ones((len(X), 0))
    edges = X[:, C[:, 1:]] - X[:, C[:, :1]]  # (M, C, 3 edges, 3)
    return np.linalg.det(np.swapaxes(edges, -1, -2))


def energy(X: np.ndarray, name: str) -> np.ndarray:
    """Mean tet energy over the decomposition tets, ``(M,)`` (docs/spec.md §2.2)."""
    T = extended(X, name)[:, _type(name).decomposition.tets]
    return ref.tet_energy(T.reshape(-1, 4, 3)).reshape(T.shape[:2]).mean(axis=1)


def to_frame(X: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Cells ``X (M, k, 3)`` in their target frames: ``W^{-1} (x_j - x_0)`` (§4.11)."""
    return np.einsum("mij,mkj->mki", np.linalg.inv(W), X - X[:, :1])


def from_frame(Y: np.ndarray, W: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Cells ``Y`` back from the frames of the cells ``X``: ``x_0 + W y``."""
    return X[:, :1] + np.einsum("mij,mkj->mki", W, Y)


def target_quality(X: np.ndarray, name: str, W: np.ndarray | None) -> tuple:
    """:func:`quality` against the targets ``W (M, 3, 3)`` (None: regular)."""
    return quality(X if W is None else to_frame(X, W), name)


def getme_transform(
    X: np.ndarray, name: str, sigma: float, relaxation: float, W: np.ndarray | None = None
) -> np.ndarray:
    """docs/spec.md §4 step 1 for cells ``X (M, k, 3)``: decomposition GETMe, scaling, relaxation.

    Every decomposition tet takes a classic GETMe step; a real node moves to the
    mean of its images; the result is scaled about its vertex centroid to the
    old mean edge length, then ``(1 - ρ) X + ρ X'``. With targets ``W``: all of it in the
    cells' frames (:func:`to_frame`), scaled to mean edge 1 there, mapped back.
    """
    if W is not None:
        Y = getme_transform_at(to_frame(X, W), name, sigma, relaxation, goal=1.0)
        return from_frame(Y, W, X)
    return getme_transform_at(X, name, sigma, relaxation)


def getme_transform_at(
    X: np.ndarray, name: str, sigma: float, relaxation: float, goal: float | None = None
) -> np.ndarray:
    """:func:`getme_transform` in one frame, scaled to mean edge ``goal`` (None: the old)."""
    d = _type(name).decomposition
    M, k = X.shape[:2]
    moved = ref.tet_getme(extended(X, name)[:, d.tets], sigma)  # (M, nt, 4, 3)
    total = np.zeros((M, k, 3))
    for v in range(4):
        idx = d.tets[:, v]
        real = idx < k
        np.add.at(total, (slice(None), idx[real]), moved[:, real, v])
    new = total / d.images[None, :, None]
    e = _type(name).edges

    def mean_edge(Y):
        return np.linalg.norm(Y[:, e[:, 0]] - Y[:, e[:, 1]], axis=-1).mean(axis=1)

    old_len = mean_edge(X) if goal is None else np.full(M, goal)
    new_len = mean_edge(new)
    s = np.where(new_len > 0.0, old_len / np.where(new_len > 0.0, new_len, 1.0), 1.0)
    c = new.mean(axis=1, keepdims=True)
    scaled = c + s[:, None, None] * (new - c)
    return (1.0 - relaxation) * X + relaxation * scaled


def reset_invalid(
    P: np.ndarray,
    P_old: np.ndarray,
    cells: dict[str, np.ndarray],
    free: np.ndarray,
    targets: dict | None = None,
) -> int:
    """docs/spec.md §4 step 3 in place on ``P``: reset the (free) nodes of invalid cells until
    every cell is valid; returns the number of nodes reset."""
    reset = np.zeros(len(P), dtype=bool)
    while True:
        bad = np.zeros(len(P), dtype=bool)
        for t, c in cells.items():
            _, ok = target_quality(P[c], t, (targets or {}).get(t))
            bad[c[~ok].ravel()] = True
        if not bad.any():
            return int(reset.sum())
        new = bad & ~reset & free
        P[new] = P_old[new]
        reset |= new


def getme_iteration(
    P: np.ndarray,
    cells: dict[str, np.ndarray],
    free: np.ndarray,
    sigma: float,
    relaxation: float = 1.0,
    eta: float = 0.0,
    reset: bool = True,
    targets: dict | None = None,
) -> tuple[np.ndarray, int]:
    """One GETMe simultaneous iteration (docs/spec.md §4 steps 1-3): ``(new points, #nodes
    reset)``.

    ``free (P,)`` bool: nodes allowed to move. Weights ``w = (1 - q)^η``, ``q`` the
    normalized quality at ``P`` (``η = 0``: 1). ``reset=False``: without step 3 ("basic
    GETMe", the untangling kick of §4.8).
    """
    P = np.asarray(P, dtype=np.float64)
    num = np.zeros_like(P)
    den = np.zeros(len(P))
    targets = targets or {}
    for t, c in cells.items():
        q, _ = target_quality(P[c], t, targets.get(t))
        w = np.ones(len(c)) if eta == 0.0 else np.maximum(1.0 - q, 0.0) ** eta
        Y = getme_transform(P[c], t, sigma, relaxation, targets.get(t))
        np.add.at(num, c.ravel(), (w[:, None, None] * Y).reshape(-1, 3))
        np.add.at(den, c.ravel(), np.repeat(w, c.shape[1]))
    move = free & (den > 0.0)
    new = P.copy()
    new[move] = num[move] / den[move, None]
    return new, reset_invalid(new, P, cells, free, targets) if reset else 0


def laplace_iteration(
    P: np.ndarray, cells: dict[str, np.ndarray], free: np.ndarray, targets: dict | None = None
) -> tuple[np.ndarray, int]:
    """One smart-Laplacian pass (docs/spec.md §4): ``(new points, #nodes reset)``.

    Candidate of free node ``i``: the mean of its edge neighbours; accepted if,
    with only ``i`` moved, every cell touching ``i`` stays valid and their summed
    normalized quality strictly increases. Accepted moves are applied together,
    then the invalid-cell reset.
    """
    P = np.asarray(P, dtype=np.float64)
    n = len(P)
    edges = np.concatenate([c[:, _type(t).edges].reshape(-1, 2) for t, c in cells.items()])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    both = np.concatenate([edges, edges[:, ::-1]])
    count = np.bincount(both[:, 0], minlength=n)
    cand = np.zeros_like(P)
    np.add.at(cand, both[:, 0], P[both[:, 1]])
    cand /= np.maximum(count, 1)[:, None]
    old_sum, new_sum = np.zeros(n), np.zeros(n)
    all_valid = np.ones(n, dtype=bool)
    in_cells = np.zeros(n, dtype=bool)
    targets = targets or {}
    for t, c in cells.items():
        q, _ = target_quality(P[c], t, targets.get(t))
        in_cells[c.ravel()] = True
        for j in range(c.shape[1]):
            X = P[c].copy()
            X[:, j] = cand[c[:, j]]
            qj, ok = target_quality(X, t, targets.get(t))
            np.add.at(old_sum, c[:, j], q)
            np.add.at(new_sum, c[:, j], qj)
            np.logical_and.at(all_valid, c[:, j], ok)
    accept = free & (count > 0) & in_cells & all_valid & (new_sum > old_sum)
    new = P.copy()
    new[accept] = cand[accept]
    return new, reset_invalid(new, P, cells, free, targets)


# --- untangling (docs/spec.md §4.8) -----------------------------------------------------------


def _hinge(d: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``max(0, 1 - d / θ)²`` per determinant, 0 where ``θ <= 0``; ``theta (M,)``."""
    th = theta[:, None]
    safe = np.where(th > 0, th, 1.0)
    return np.where(th > 0, np.maximum(0.0, 1.0 - d / safe) ** 2, 0.0)


def untangle_terms(X: np.ndarray, name, theta_tet=None, theta_corner=None):
    """``(F (M,), mean |d| of the decomposition tets (M,), mean |d| of the corners (M,))`` of
    cells ``X (M, k, 3)``: ``F = Σ max(0, 1 - d/θ)²`` over the tets' ``6V`` and the corners'
    ``det J`` (``θ`` None: 0, no energy)."""
    X = np.asarray(X, dtype=np.float64)
    T = extended(X, name)[:, _type(name).decomposition.tets]
    dt = np.linalg.det(T[:, :, 1:] - T[:, :, :1])  # rows p_i - p_0: det of the transpose
    dc = corner_determinants(X, name)
    zero = np.zeros(len(X))
    f = _hinge(dt, zero if theta_tet is None else np.asarray(theta_tet, float)).sum(axis=1)
    f += _hinge(dc, zero if theta_corner is None else np.asarray(theta_corner, float)).sum(axis=1)
    mean_c = np.abs(dc).mean(axis=1) if dc.shape[1] else zero
    return f, np.abs(dt).mean(axis=1), mean_c


@dataclass
class _Star:
    """The cells around one node: ``(type, cell nodes (k,), local index)`` each."""

    cells: list


def _stars(cells: dict, num_points: int) -> list[_Star]:
    stars = [_Star([]) for _ in range(num_points)]
    for name, conn in cells.items():
        for row in conn:
            for local, node in enumerate(row):
                stars[node].cells.append((name, row, local))
    return stars


def _edge_neighbours(cells: dict, num_points: int) -> list[set]:
    nb: list[set] = [set() for _ in range(num_points)]
    for name, conn in cells.items():
        for a, b in _type(name).edges:
            for row in conn:
                nb[row[a]].add(int(row[b]))
                nb[row[b]].add(int(row[a]))
    return nb


def untangle_sweeps(mesh: Mesh, P: np.ndarray, movable: np.ndarray, nodes, tau: float,
                    count: int, steps: int = 3, halvings: int = 30, fd: float = 1e-5):  # fmt: skip
    """``count`` Gauss-Seidel untangling sweeps over ``nodes`` (docs/spec.md §4.8), from the
    spec: per node, thresholds ``θ = τ max(mean |d|, 1e-3 L³)`` of its cells (``L`` its mean
    edge length), then ``steps`` steepest-descent
    steps on ``F`` with a central-difference gradient (step ``fd L``) and a halving line search
    from ``L / |∇F|``. Returns the new points (float64) and the last sweep's summed ``F``."""
    P = np.array(P, dtype=np.float64)
    cells = mesh_cells(mesh)
    stars = _stars(cells, len(P))
    nb = _edge_neighbours(cells, len(P))
    total = 0.0
    for _ in range(count):
        total = 0.0
        for i in nodes:
            if not movable[i] or not nb[i]:
                continue
            L = np.linalg.norm(P[sorted(nb[i])] - P[i], axis=1).mean()
            if L > 0:
                total += _visit(P, i, stars[i].cells, L, tau, steps, halvings, fd)
    return P, total


def _visit(P, i, star, L, tau, steps, halvings, fd) -> float:
    floor = 1e-3 * L**3
    theta = []
    for name, row, _ in star:
        _, st, sc = untangle_terms(P[row][None], name)
        theta.append((tau * max(st[0], floor), tau * max(sc[0], floor)))

    def F(x):
        total = 0.0
        for (name, row, local), (tt, tc) in zip(star, theta, strict=True):
            X = P[row].copy()
            X[local] = x
            total += untangle_terms(X[None], name, [tt], [tc])[0][0]
        return total

    x = P[i].copy()
    f0 = F(x)
    h = fd * L
    for _ in range(steps):
        if f0 == 0.0:
            break
        g = np.array([F(x + h * e) - F(x - h * e) for e in np.eye(3)])
        gn = np.linalg.norm(g)
        if not gn > 0:
            break
        step = L / gn
        for _ in range(halvings):
            f = F(x - step * g)
            if f < f0:
                x, f0 = x - step * g, f
                break
            step *= 0.5
        else:
            break
    P[i] = x
    return f0
