"""Sliding nodes: keep boundary, interface and tagged-surface nodes on their surface
(docs/spec.md §4.3).

The constraint is the union of the polygons given (boundary faces, region interfaces,
tagged triangles and quads) at the *input* positions. Its **feature edges** are the
edges with other than two faces (an open rim, a T-junction where an interface meets the
boundary) and the edges whose two faces' normals differ by more than the feature angle,
plus tagged lines. A node on exactly two feature edges slides along its feature curve;
a node on one or three or more (a **feature corner**) is held; every other node slides
on its **patch**, the faces connected across non-feature edges. After every smoothing
step each sliding node is projected to the closest point of its own patch (among the
triangles around where it was, ``kernels.surface.closest_near``: a walk that follows the
node, 25x faster than trimesh's R-tree query over the whole patch, which took 95 % of a
sliding run) or curve (closest point on its segments), so no node crosses a feature edge
or leaves the input's surface.

With ``surface="smooth"`` (the default) the closest point is then lifted onto a curved
surface through the input's nodes (docs/spec.md §4.3, "The sliding surface"): on a patch
Phong's projection with shape factor 1/2, ``x* = x + ½ Σ_i b_i ((x_i − x)·n_i) n_i`` over
the triangle's corners ``x_i`` with barycentric coordinates ``b_i`` and the patch's
area-weighted unit node normals ``n_i``; on a curve the cubic Hermite segment through its
end nodes with the curve's tangents there. Both pass through every input node and
reproduce flat patches and straight curves exactly, so a node that does not move stays
where it is. The factor 1/2 makes the surface exact to second order on a sphere or a
cylinder (a triangle of angular radius θ on the unit sphere lifts its centroid to radius
``cos θ (1 + α sin²θ)``: 1 + O(θ⁴) for α = 1/2, where Phong's usual 3/4 overshoots and
the facet sinks by ``1 − cos θ``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .topology import distinct_polygons

#: The sliding surfaces (module docstring): curved through the input's nodes, or its facets.
SURFACES = ("smooth", "faceted")
#: ``slide_surface="auto"``: a volume mesh's boundary slides on the smooth surface (it keeps a
#: curved boundary's volume), a surface mesh (a polygon run, docs/spec.md §4.12) on its own
#: facets (its nodes then stay on the input surface exactly).
AUTO_SURFACE = {"volume": "smooth", "polygons": "faceted"}
#: Phong's shape factor: 1/2 is exact to second order on spheres and cylinders (docstring).
PHONG_FACTOR = 0.5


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


class Slider:
    """The sliding constraint of one smoothing run (module docstring).

    ``nodes``: the sliding node ids; ``corners``: feature corners (held). ``held (P,)``:
    nodes already held for another reason, which neither slide nor count as corners.
    """

    def __init__(
        self, points, polygons, curves, feature_angle: float, held, surface: str = "smooth",
        face_normals: list[np.ndarray] | None = None,
    ) -> None:  # fmt: skip
        self.smooth = surface == "smooth"
        self.points0 = np.array(points, dtype=np.float64)
        # ``face_normals`` (one array per polygon array, which are then distinct): the normals
        # the feature angle compares instead of the faces' own (a polygon run's reference
        # normals, so that an inverted polygon's fold is no feature edge).
        faces = distinct_polygons(polygons) if face_normals is None else list(polygons)
        edges, face_of, normals = self._edges(faces)
        if face_normals is not None:
            normals = np.concatenate(face_normals) if face_normals else normals
        feature, joins = self._feature_edges(edges, face_of, normals, feature_angle)
        feature = np.unique(np.sort(np.concatenate([feature, curves]).astype(np.int64), 1), axis=0)
        P = len(self.points0)
        degree = np.bincount(feature.ravel(), minlength=P)
        surface_nodes = np.unique(np.concatenate([f.ravel() for f in faces])) if faces else []
        on_feature = degree > 0
        curve_node = on_feature & (degree == 2) & ~held
        kink = np.zeros(P, dtype=bool)
        kink[self._kinks(feature, curve_node, feature_angle)] = True
        self.corners = np.flatnonzero(on_feature & ((degree != 2) | kink) & ~held)
        curve_node &= ~kink
        patch_node = np.zeros(P, dtype=bool)
        patch_node[surface_nodes] = True
        patch_node &= ~on_feature & ~held
        self._patches = self._build_patches(faces, joins, patch_node)
        self.nodes = np.flatnonzero(patch_node | curve_node)
        self._kind = np.zeros(P, dtype=np.int64)
        self._kind[patch_node] = 1
        self._kind[curve_node] = 2
        self._axis = self._axes(faces, feature, patch_node, curve_node)
        self._curves = self._build_curves(feature, curve_node)

    def patch_mask(self) -> np.ndarray:
        """``(P,)`` bool: the nodes that slide on a patch (not along a curve)."""
        return self._kind == 1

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
        nodes, pairs = _curve_neighbours(feature, curve_node)
        chord = np.zeros_like(X)
        chord[nodes] = X[pairs[:, 1]] - X[pairs[:, 0]]  # from one neighbour to the other
        axis[curve_node] = chord[curve_node]
        norm = np.linalg.norm(axis, axis=1, keepdims=True)
        return np.where(norm > 0, axis / np.maximum(norm, 1e-300), 0.0)

    def _kinks(self, feature, curve_node, feature_angle: float) -> np.ndarray:
        """The nodes on two feature edges that turn by more than ``feature_angle`` there (a
        plate's rim corner, a kinked tagged line): held as corners, since a node sliding
        through a kink would cut it off."""
        nodes, pairs = _curve_neighbours(feature, curve_node)
        X = self.points0
        d0 = X[nodes] - X[pairs[:, 0]]
        d1 = X[pairs[:, 1]] - X[nodes]
        lengths = np.linalg.norm(d0, axis=1) * np.linalg.norm(d1, axis=1)
        cos = (d0 * d1).sum(axis=1) / np.maximum(lengths, 1e-300)
        return nodes[cos < np.cos(np.radians(feature_angle))]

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
        """Per patch a :class:`_Patch`: its triangles, with the unit normals of their vertices
        (the patch's area-weighted node normals, a fan centre's the mean of its polygon's).
        Polygons are fanned from their centroid, which the smooth surface lifts onto itself
        (:func:`_lift_centre`)."""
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
            normals = self._node_normals(parts)
            vertices, tris, vnormals = self._fan_patch(parts, normals)
            out.append(_Patch.of(nodes, vertices, tris, vnormals))
        return out

    def _fan_patch(self, parts: list[np.ndarray], normals: np.ndarray):
        """``(vertices (V, 3), triangles (T, 3), unit vertex normals (V, 3))`` of one patch:
        the input's points, then the centres its polygons are fanned from (their centroids,
        lifted onto the smooth surface by :func:`_lift_centre` with ``surface="smooth"``;
        their normals the sum of the polygon's node normals)."""
        X = self.points0
        extra, extra_normals, tris = [], [], []
        start = len(X)
        for f in parts:
            if f.shape[1] == 3:
                tris.append(f)
                continue
            centre = X[f].mean(axis=1)
            if self.smooth:
                centre = _lift_centre(X, normals, f, centre)
            c = start + np.arange(len(f))
            start += len(f)
            nxt = np.roll(f, -1, axis=1)
            tris.append(
                np.stack([f, nxt, np.broadcast_to(c[:, None], f.shape)], -1).reshape(-1, 3)
            )
            extra.append(centre)
            extra_normals.append(_unit(normals[f].sum(axis=1)))
        return np.vstack([X, *extra]), np.concatenate(tris), np.vstack([normals, *extra_normals])

    def _node_normals(self, parts: list[np.ndarray]) -> np.ndarray:
        """Unit node normals ``(P, 3)`` of one patch's polygons ``parts``: Newell's
        unnormalised normals summed at their nodes (zero off the patch)."""
        X = self.points0
        n = np.zeros_like(X)
        for f in parts:
            p = X[f]
            np.add.at(n, f.ravel(), np.repeat(np.cross(p, np.roll(p, -1, 1)).sum(1),
                                               f.shape[1], axis=0))  # fmt: skip
        return _unit(n)

    def _build_curves(self, feature, curve_node):
        """Per feature curve: ``(node ids, segment starts (S, 3), segment vectors (S, 3),
        unit tangents at both ends (2, S, 3))``: at a curve node the curve's (:meth:`_axes`,
        turned along the segment), at a corner the segment's own direction."""
        inner = curve_node[feature[:, 0]] & curve_node[feature[:, 1]]
        label = _labels(len(self.points0), feature[inner, 0], feature[inner, 1])
        out = []
        for c in np.unique(label[curve_node]):
            nodes = np.flatnonzero(curve_node & (label == c))
            segs = feature[np.isin(feature[:, 0], nodes) | np.isin(feature[:, 1], nodes)]
            a, b = self.points0[segs[:, 0]], self.points0[segs[:, 1]]
            d = b - a
            unit = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
            ends = []
            for end in segs.T:
                t = np.where(curve_node[end][:, None], self._axis[end], unit)
                ends.append(t * np.where((t * d).sum(axis=1) < 0, -1.0, 1.0)[:, None])
            out.append((nodes, a, d, np.stack(ends)))
        return out

    # -- projection -----------------------------------------------------------------------

    def project(self, P: np.ndarray) -> None:
        """Move every sliding node of ``P (P, 3)`` to the closest point of its constraint
        (lifted onto the smooth surface with ``surface="smooth"``)."""
        from ..kernels.surface import closest_near

        for patch in self._patches:
            closest = np.empty((len(patch.nodes), 3))
            tri = np.empty(len(patch.nodes), dtype=np.int64)
            closest_near(P, patch.nodes, patch.anchor, patch.vertices, patch.faces,
                         patch.vf_ptr, patch.vf_idx, closest, tri)  # fmt: skip
            if self.smooth:
                closest = phong(patch.vertices, patch.faces[tri], patch.normals, closest)
            P[patch.nodes] = closest
        for nodes, a, d, tangents in self._curves:
            y, seg, t = _closest_on_segments(P[nodes], a, d)
            if self.smooth:
                y = hermite(a[seg], d[seg], tangents[0, seg], tangents[1, seg], t)
            P[nodes] = y


@dataclass(eq=False)
class _Patch:
    """One sliding patch: its sliding ``nodes``, its triangles ``faces (T, 3)`` over
    ``vertices`` (the input's points, then its polygons' fan centres), their unit
    ``normals``, the triangles of each vertex (CSR ``vf_ptr``, ``vf_idx``) and each node's
    ``anchor`` vertex, where the search for its closest point starts
    (``kernels.surface.closest_near``, which moves it along)."""

    nodes: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    vf_ptr: np.ndarray
    vf_idx: np.ndarray
    anchor: np.ndarray

    @classmethod
    def of(cls, nodes, vertices, faces, normals) -> _Patch:
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        vf_idx = np.argsort(faces.ravel(), kind="stable") // 3
        vf_ptr = np.zeros(len(vertices) + 1, dtype=np.int64)
        np.cumsum(np.bincount(faces.ravel(), minlength=len(vertices)), out=vf_ptr[1:])
        return cls(np.ascontiguousarray(nodes, dtype=np.int64), np.ascontiguousarray(vertices),
                   faces, normals, vf_ptr, vf_idx.astype(np.int64),
                   np.array(nodes, dtype=np.int64))  # fmt: skip


def _curve_neighbours(feature: np.ndarray, curve_node: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(nodes (n,), neighbours (n, 2))``: the curve nodes (on exactly two of the feature
    edges ``feature (F, 2)``) and their two neighbours along the curve, ascending by node."""
    both = np.concatenate([feature, feature[:, ::-1]])  # (node, neighbour) pairs
    both = both[curve_node[both[:, 0]]]
    both = both[np.lexsort((both[:, 1], both[:, 0]))]  # each curve node: 2 rows
    return both[0::2, 0], both[:, 1].reshape(-1, 2)


def _unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` scaled to length 1 (zero rows stay zero)."""
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(norm > 0, v / np.maximum(norm, 1e-300), 0.0)


def _lift_centre(
    X: np.ndarray, normals: np.ndarray, polygons: np.ndarray, centres: np.ndarray
) -> np.ndarray:
    """The fan centres ``centres (F, 3)`` of ``polygons (F, s)`` lifted as Phong lifts a point
    with equal weights ``1/s`` on the polygon's nodes: ``c + ½ Σ_i ((x_i − c)·n_i) n_i / s``."""
    v, n = X[polygons], normals[polygons]  # (F, s, 3)
    lift = np.einsum("fij,fij->fi", v - centres[:, None, :], n)
    return centres + PHONG_FACTOR * np.einsum("fi,fij->fj", lift, n) / polygons.shape[1]


def phong(vertices: np.ndarray, tri: np.ndarray, normals: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Phong's projection, shape factor :data:`PHONG_FACTOR`, of points ``x (n, 3)`` on the
    triangles ``tri (n, 3)`` of ``vertices`` with unit vertex ``normals`` (module docstring):
    the curved surface through the vertices whose tangent planes there are normal to
    ``normals``."""
    v = vertices[tri]  # (n, 3, 3)
    b = _barycentric(v, x)
    n = normals[tri]
    lift = np.einsum("nij,nij->ni", v - x[:, None, :], n)  # (x_i - x) . n_i
    return x + PHONG_FACTOR * np.einsum("ni,nij->nj", b * lift, n)


def _barycentric(v: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Barycentric coordinates ``(n, 3)`` of points ``x`` in triangles ``v (n, 3, 3)``."""
    e1, e2, r = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], x - v[:, 0]
    d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    r1, r2 = (r * e1).sum(1), (r * e2).sum(1)
    det = np.maximum(d11 * d22 - d12 * d12, 1e-300)
    b1 = (d22 * r1 - d12 * r2) / det
    b2 = (d11 * r2 - d12 * r1) / det
    return np.stack([1.0 - b1 - b2, b1, b2], axis=1)


def hermite(
    a: np.ndarray, d: np.ndarray, ta: np.ndarray, tb: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """Points at ``t (n,)`` of the cubic Hermite segments from ``a`` to ``a + d`` with unit
    end tangents ``ta``, ``tb``, scaled to ``|d| / cos²(φ/4)`` (``φ`` the angle between
    them): the length that makes the segment follow a circular arc of turn ``φ`` to sixth
    order (the Bézier circle ``4 tan(φ/4) R``, with the chord ``|d| = 2 R sin(φ/2)``)."""
    cos_phi = np.clip((ta * tb).sum(axis=1), -1.0, 1.0)
    cos_quarter2 = 0.5 * (1.0 + np.sqrt(0.5 * (1.0 + cos_phi)))  # cos²(φ/4)
    L = (np.linalg.norm(d, axis=1) / cos_quarter2)[:, None]
    t = t[:, None]
    h10 = t * (1 - t) ** 2
    h11 = t * t * (t - 1)
    h01 = t * t * (3 - 2 * t)
    return a + h01 * d + L * (h10 * ta + h11 * tb)


def _closest_on_segments(
    x: np.ndarray, a: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point to each ``x (n, 3)`` on the segments ``a + t d``, ``t in [0, 1]``:
    ``(points (n, 3), segment (n,), t (n,))``."""
    out = np.empty_like(x)
    seg = np.empty(len(x), dtype=np.int64)
    par = np.empty(len(x))
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    step = max(1, 2_000_000 // max(len(a), 1))
    for s in range(0, len(x), step):
        r = x[s : s + step, None, :] - a[None]  # (n, S, 3)
        t = np.clip(np.einsum("nsj,sj->ns", r, d) / dd, 0.0, 1.0)
        y = a[None] + t[..., None] * d[None]
        best = np.argmin(((x[s : s + step, None, :] - y) ** 2).sum(axis=-1), axis=1)
        rows = np.arange(len(best))
        out[s : s + step] = y[rows, best]
        seg[s : s + step] = best
        par[s : s + step] = t[rows, best]
    return out, seg, par
