"""Sliding nodes: keep boundary, interface and tagged-surface nodes on their surface
(docs/spec.md §4.3).

The constraint is the union of the polygons given (boundary faces, region interfaces,
tagged triangles and quads) at the *input* positions. Its **feature edges** are the
edges with other than two faces (an open rim, a T-junction where an interface meets the
boundary) and the edges whose two faces' normals differ by more than the feature angle,
plus tagged lines. A node on exactly two feature edges slides along its feature curve;
a node on one or three or more (a **feature corner**) is held; every other node slides
on its **patch**, the faces connected across non-feature edges. After every smoothing
step each sliding node is projected to the closest point of its own patch (trimesh's
proximity query, an R-tree over the patch's triangles) or curve (closest point on its
segments), so no node crosses a feature edge or leaves the input's surface.
"""

from __future__ import annotations

import numpy as np

from .topology import distinct_polygons


def _labels(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected-component labels of ``n`` items joined by the pairs ``(a[i], b[i])``."""
    label = np.arange(n)
    while True:
        low = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, a, low)
        np.minimum.at(new, b, low)
        new = new[new]  # pointer jumping: halves the remaining path each time
        if np.array_equal(new, label):
            return label
        label = new


def _newell_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals of polygons ``faces (F, s)`` (Newell's method; right-hand rule)."""
    p = points[faces]
    q = np.roll(p, -1, axis=1)
    n = np.cross(p, q).sum(axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _fan(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(extra vertices, triangles)`` of polygons fanned from their centroids (triangles
    kept); triangle vertex ids beyond ``len(points)`` index the extra vertices."""
    if faces.shape[1] == 3:
        return np.zeros((0, 3)), faces
    c = len(points) + np.arange(len(faces))
    a, b = faces, np.roll(faces, -1, axis=1)
    tris = np.stack([a, b, np.broadcast_to(c[:, None], faces.shape)], axis=-1).reshape(-1, 3)
    return points[faces].mean(axis=1), tris


class Slider:
    """The sliding constraint of one smoothing run (module docstring).

    ``nodes``: the sliding node ids; ``corners``: feature corners (held). ``held (P,)``:
    nodes already held for another reason, which neither slide nor count as corners.
    """

    def __init__(self, points, polygons, curves, feature_angle: float, held) -> None:
        import trimesh  # noqa: F401  (imported here: trimesh is slow to import)

        self.points0 = np.array(points, dtype=np.float64)
        faces = distinct_polygons(polygons)
        edges, face_of, normals = self._edges(faces)
        feature, joins = self._feature_edges(edges, face_of, normals, feature_angle)
        feature = np.unique(np.sort(np.concatenate([feature, curves]).astype(np.int64), 1), axis=0)
        P = len(self.points0)
        degree = np.bincount(feature.ravel(), minlength=P)
        surface_nodes = np.unique(np.concatenate([f.ravel() for f in faces])) if faces else []
        on_feature = degree > 0
        self.corners = np.flatnonzero(on_feature & (degree != 2) & ~held)
        curve_node = on_feature & (degree == 2) & ~held
        patch_node = np.zeros(P, dtype=bool)
        patch_node[surface_nodes] = True
        patch_node &= ~on_feature & ~held
        self._patches = self._build_patches(faces, joins, patch_node)
        self._curves = self._build_curves(feature, curve_node)
        self.nodes = np.flatnonzero(patch_node | curve_node)
        self._kind = np.zeros(P, dtype=np.int64)
        self._kind[patch_node] = 1
        self._kind[curve_node] = 2
        self._axis = self._axes(faces, feature, patch_node, curve_node)

    def tangent_constraints(self, P: int) -> tuple[np.ndarray, np.ndarray]:
        """``(kind (P,), axis (P, 3))`` for GETMe sequential, which cannot query the surface:
        kind 1 moves within the plane normal to ``axis`` (patch nodes: the mean normal of
        their faces), kind 2 along ``axis`` (curve nodes: the chord of their two
        neighbours), kind 0 freely. Afterwards :meth:`project` puts them back."""
        assert P == len(self._kind)
        return self._kind, self._axis

    # -- construction ---------------------------------------------------------------------

    def _axes(self, faces, feature, patch_node, curve_node) -> np.ndarray:
        """Unit normals of patch nodes and unit tangents of curve nodes, ``(P, 3)``."""
        X = self.points0
        axis = np.zeros_like(X)
        for f in faces:  # area-weighted: Newell's unnormalised normal
            p = X[f]
            n = np.cross(p, np.roll(p, -1, axis=1)).sum(axis=1)
            np.add.at(axis, f.ravel(), np.repeat(n, f.shape[1], axis=0))
        axis[~patch_node] = 0.0
        both = np.concatenate([feature, feature[:, ::-1]])  # (node, neighbour) pairs
        both = both[curve_node[both[:, 0]]]
        both = both[np.lexsort((both[:, 1], both[:, 0]))]  # each curve node: 2 rows
        nodes, pairs = both[0::2, 0], both[:, 1].reshape(-1, 2)
        chord = np.zeros_like(X)
        chord[nodes] = X[pairs[:, 1]] - X[pairs[:, 0]]  # from one neighbour to the other
        axis[curve_node] = chord[curve_node]
        norm = np.linalg.norm(axis, axis=1, keepdims=True)
        return np.where(norm > 0, axis / np.maximum(norm, 1e-300), 0.0)

    def _edges(self, faces):
        """Directed edges ``(E, 2)`` of all faces, the global face of each, face normals."""
        edges, face_of, normals, offset = [], [], [], 0
        for f in faces:
            nxt = np.roll(f, -1, axis=1)
            edges.append(np.stack([f, nxt], axis=-1).reshape(-1, 2))
            face_of.append(np.repeat(offset + np.arange(len(f)), f.shape[1]))
            normals.append(_newell_normals(self.points0, f))
            offset += len(f)
        if not edges:
            return np.zeros((0, 2), np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
        return np.concatenate(edges), np.concatenate(face_of), np.concatenate(normals)

    @staticmethod
    def _feature_edges(edges, face_of, normals, feature_angle):
        """``(feature edges (K, 2), joined face pairs (J, 2))`` of the face union."""
        key = np.sort(edges, axis=1)
        order = np.lexsort(key.T[::-1])
        key, edges, face_of = key[order], edges[order], face_of[order]
        new = np.ones(len(key), dtype=bool)
        new[1:] = (key[1:] != key[:-1]).any(axis=1)
        group = np.cumsum(new) - 1
        count = np.bincount(group)
        start = np.flatnonzero(new)
        two = np.flatnonzero(count == 2)
        i, j = start[two], start[two] + 1
        n1, n2 = normals[face_of[i]], normals[face_of[j]]
        # Consistently oriented faces walk a shared edge in opposite directions.
        same_way = edges[i, 0] == edges[j, 0]
        cos = np.einsum("ij,ij->i", n1, n2) * np.where(same_way, -1.0, 1.0)
        sharp = cos < np.cos(np.radians(feature_angle))
        feature = np.concatenate([key[start[count != 2]], key[i[sharp]]])
        joins = np.stack([face_of[i[~sharp]], face_of[j[~sharp]]], axis=1)
        return feature, joins

    def _build_patches(self, faces, joins, patch_node):
        """Per patch: ``(node ids, trimesh of the patch's triangles)``."""
        import trimesh

        if not faces:
            return []
        sizes = [len(f) for f in faces]
        label = _labels(sum(sizes), joins[:, 0], joins[:, 1])
        node_patch = np.full(len(self.points0), -1)
        patches, offset = {}, 0
        for f in faces:
            lab = label[offset : offset + len(f)]
            for p in np.unique(lab):
                patches.setdefault(p, []).append(f[lab == p])
            node_patch[f.ravel()] = np.repeat(lab, f.shape[1])
            offset += len(f)
        out = []
        for p, parts in patches.items():
            nodes = np.flatnonzero(patch_node & (node_patch == p))
            if not len(nodes):
                continue
            extra, tris = zip(*(_fan(self.points0, f) for f in parts), strict=True)
            vertices = np.vstack([self.points0, *extra])
            tm = trimesh.Trimesh(vertices, np.concatenate(tris), process=False)
            out.append((nodes, tm))
        return out

    def _build_curves(self, feature, curve_node):
        """Per feature curve: ``(node ids, segment starts (S, 3), segment vectors (S, 3))``."""
        inner = curve_node[feature[:, 0]] & curve_node[feature[:, 1]]
        label = _labels(len(self.points0), feature[inner, 0], feature[inner, 1])
        out = []
        for c in np.unique(label[curve_node]):
            nodes = np.flatnonzero(curve_node & (label == c))
            segs = feature[np.isin(feature[:, 0], nodes) | np.isin(feature[:, 1], nodes)]
            a, b = self.points0[segs[:, 0]], self.points0[segs[:, 1]]
            out.append((nodes, a, b - a))
        return out

    # -- projection -----------------------------------------------------------------------

    def project(self, P: np.ndarray) -> None:
        """Move every sliding node of ``P (P, 3)`` to the closest point of its constraint."""
        import trimesh

        for nodes, tm in self._patches:
            closest, _, _ = trimesh.proximity.closest_point(tm, P[nodes])
            P[nodes] = closest
        for nodes, a, d in self._curves:
            P[nodes] = _closest_on_segments(P[nodes], a, d)


def _closest_on_segments(x: np.ndarray, a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Closest point to each ``x (n, 3)`` on the segments ``a + t d``, ``t in [0, 1]``."""
    out = np.empty_like(x)
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    step = max(1, 2_000_000 // max(len(a), 1))
    for s in range(0, len(x), step):
        r = x[s : s + step, None, :] - a[None]  # (n, S, 3)
        t = np.clip(np.einsum("nsj,sj->ns", r, d) / dd, 0.0, 1.0)
        y = a[None] + t[..., None] * d[None]
        best = np.argmin(((x[s : s + step, None, :] - y) ** 2).sum(axis=-1), axis=1)
        out[s : s + step] = y[np.arange(len(best)), best]
    return out
