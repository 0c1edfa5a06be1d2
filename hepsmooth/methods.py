"""The one table of methods: every transformation and mesh smoother hepsmooth offers.

Everything that names a method derives from :data:`METHODS`: ``transform`` and
``smooth`` (the transformations), ``smooth_mesh`` (the mesh smoothers), the
``--method`` choices of the command line, the NumPy reference
(:mod:`hepsmooth.testing.reference`), the docs and the benchmarks. One word means
one thing: ``getme`` is combined GETMe mesh smoothing, the paper's transformation (1)
is ``face-normal``, and GETMe on a cell's decomposition tets is ``decomposition``.

Pure data: no NumPy, no numba, importable by every layer.

Examples
--------
>>> from hepsmooth import methods
>>> methods.MESH_METHODS
('getme', 'getme-simultaneous', 'getme-sequential', 'laplace', 'laplace-plain')
>>> m = methods.METHODS["face-normal"]
>>> m.kind, m.defined_in, m.sigma, m.is_paper
('transformation', 'paper eq. (1)', 0.1, True)
>>> methods.default_sigma("decomposition"), methods.default_sigma("getme")
(2.0, 0.5)
"""

from __future__ import annotations

from dataclasses import dataclass

#: Kinds of method: one step on independent elements, or a whole-mesh smoother.
TRANSFORMATION = "transformation"
MESH = "mesh"


@dataclass(frozen=True)
class Method:
    """One entry of the method table.

    ``sigma``: default scaling factor σ (dimensionless: normals are scaled
    ``n / sqrt|n|``); ``None`` for a method without σ. ``defined_in``: the paper's
    equation or the section of ``docs/spec.md`` that defines it. ``node_rule``: for
    the paper's transformations, ``(base from face centroid, base adds σν, apex from
    face centroid, apex adds σν)`` (``docs/spec.md`` §1.3); ``None`` otherwise.
    ``phases``: for mesh smoothers, the phases run one after the other
    (``"simultaneous"``, ``"sequential"``, ``"laplace"``, ``"centroidal"``).
    """

    name: str
    kind: str
    title: str
    defined_in: str
    sigma: float | None
    applies_to: str
    node_rule: tuple[bool, bool, bool, bool] | None = None
    phases: tuple[str, ...] = ()

    @property
    def is_paper(self) -> bool:
        """One of the seed paper's five transformations."""
        return self.node_rule is not None


#: Default σ of the paper's transformations (the paper's own value).
PAPER_SIGMA = 0.1
#: Default σ of decomposition GETMe on independent elements (``smooth``): the fastest σ
#: that regularized 100 % of both test sets of the regularization study (the figures:
#: docs/decisions.md, "Measurements behind the API defaults").
DECOMPOSITION_SIGMA = 2.0
#: Default σ of GETMe mesh smoothing (both phases): the best combined minimum on the
#: shipped sample among σ of equal mean quality (docs/decisions.md, "Measurements behind
#: the API defaults").
MESH_SIGMA = 0.5

_PYRAMIDS = "n-gonal pyramids, n = 3..64"

METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "decomposition",
            TRANSFORMATION,
            "decomposition GETMe: classic tet GETMe on every decomposition tet, "
            "each node to the mean of its images (regularizes n = 3..6 from any valid start,"
            " n = 7 from near-regular ones)",
            "docs/spec.md §1.4",
            DECOMPOSITION_SIGMA,
            "n-gonal pyramids and bipyramids, n = 3..64; every cell type of a mesh",
        ),
        Method(
            "face-normal",
            TRANSFORMATION,
            "every node moves along the scaled normal of its assigned face",
            "paper eq. (1)",
            PAPER_SIGMA,
            f"{_PYRAMIDS} (orientation='paper': heptahedra only)",
            (False, True, False, True),
        ),
        Method(
            "apex",
            TRANSFORMATION,
            "only the apex moves, along the base normal",
            "paper eq. (2)",
            PAPER_SIGMA,
            _PYRAMIDS,
            (False, False, False, True),
        ),
        Method(
            "centroid",
            TRANSFORMATION,
            "every node moves to its face centroid plus the scaled face normal",
            "paper eq. (3)",
            PAPER_SIGMA,
            _PYRAMIDS,
            (True, True, True, True),
        ),
        Method(
            "apex-centroid",
            TRANSFORMATION,
            "base nodes to their face centroids, the apex to the base centroid plus σν",
            "paper eq. (4)",
            PAPER_SIGMA,
            _PYRAMIDS,
            (True, False, True, True),
        ),
        Method(
            "apex-centroid-fixed-base",
            TRANSFORMATION,
            "base fixed, the apex to the base centroid plus σν",
            "paper eq. (5)",
            PAPER_SIGMA,
            _PYRAMIDS,
            (False, False, True, True),
        ),
        Method(
            "getme",
            MESH,
            "combined GETMe: simultaneous, then sequential on its result",
            "docs/spec.md §4",
            MESH_SIGMA,
            "volume, planar and surface meshes",
            phases=("simultaneous", "sequential"),
        ),
        Method(
            "getme-simultaneous",
            MESH,
            "GETMe simultaneous: every cell transformed, nodes averaged (raises the mean)",
            "docs/spec.md §4",
            MESH_SIGMA,
            "volume, planar and surface meshes",
            phases=("simultaneous",),
        ),
        Method(
            "getme-sequential",
            MESH,
            "GETMe sequential: the worst cell first (raises the minimum)",
            "docs/spec.md §4",
            MESH_SIGMA,
            "volume, planar and surface meshes",
            phases=("sequential",),
        ),
        Method(
            "laplace",
            MESH,
            "smart Laplacian: a node to the mean of its neighbours if quality rises",
            "docs/spec.md §4",
            None,
            "volume, planar and surface meshes",
            phases=("laplace",),
        ),
        Method(
            "laplace-plain",
            MESH,
            "plain Laplacian: every node to the mean of its cells' centroids, no quality test",
            "docs/spec.md §4.5",
            None,
            "volume, planar and surface meshes",
            phases=("centroidal",),
        ),
    )
}


def names(kind: str) -> tuple[str, ...]:
    """Names of the methods of one kind (``TRANSFORMATION`` or ``MESH``), in table order."""
    return tuple(m.name for m in METHODS.values() if m.kind == kind)


#: ``transform`` / ``smooth`` methods and ``smooth_mesh`` methods, in table order.
TRANSFORMATIONS = names(TRANSFORMATION)
MESH_METHODS = names(MESH)
#: The seed paper's five transformations.
PAPER_METHODS = tuple(m.name for m in METHODS.values() if m.is_paper)
#: Defaults of ``smooth`` and ``smooth_mesh``.
DEFAULT_TRANSFORMATION = "decomposition"
DEFAULT_MESH_METHOD = "getme"
#: What every mesh method does first with a start mesh that has invalid cells
#: (``smooth_mesh(untangle=...)``, ``--untangle``; docs/spec.md §4.8): untangle it, or refuse.
UNTANGLE_MODES = ("auto", "off")
DEFAULT_UNTANGLE = "auto"


def default_sigma(name: str) -> float | None:
    """The default σ of method ``name``."""
    return METHODS[name].sigma


def markdown_table() -> str:
    """The method table as Markdown (the README and ``docs/`` quote it)."""
    rows = ["| method | kind | what it does | defined in | default σ | applies to |"]
    rows.append("|---|---|---|---|---|---|")
    for m in METHODS.values():
        sigma = "–" if m.sigma is None else f"{m.sigma:g}"
        rows.append(
            f"| `{m.name}` | {m.kind} | {m.title} | {m.defined_in} | {sigma} | {m.applies_to} |"
        )
    return "\n".join(rows)
