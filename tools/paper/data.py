"""The paper tool's inputs: the transcribed examples, σ, the option sets, the numbering.

The printed values of the seed paper are transcribed in the package data file
``hepsmooth/data/paper_examples.json``; :func:`load_examples` reads it (or another
file of the same form). The paper's five transformations are numbered by their
equation (1)-(5), taken from :data:`hepsmooth.methods.PAPER_METHODS`.
"""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from hepsmooth.methods import METHODS, PAPER_METHODS, PAPER_SIGMA

#: σ of every example unless it says otherwise (the paper's value).
SIGMA = PAPER_SIGMA
DEFAULT_OUTPUT = "docs/reproduction.md"
#: Where the examples file lives: package, resource name, and its path in the repository.
EXAMPLES_PACKAGE = "hepsmooth.data"
EXAMPLES_RESOURCE = "paper_examples.json"
EXAMPLES_PATH = "hepsmooth/data/paper_examples.json"

#: Option sets scanned when a row does not reproduce: (orientation, scaling).
OPTION_SETS = (
    ("paper", "sqrt"),
    ("paper", "unit"),
    ("consistent", "sqrt"),
    ("consistent", "unit"),
)


def equation_number(name: str) -> int:
    """The paper's equation number of transformation ``name`` (from ``Method.defined_in``)."""
    match = re.fullmatch(r"paper eq\. \((\d+)\)", METHODS[name].defined_in)
    if match is None:
        raise ValueError(f"{name!r} is not one of the paper's transformations")
    return int(match.group(1))


#: Equation number -> method name, (1) ... (5).
EQUATIONS: dict[int, str] = {equation_number(name): name for name in PAPER_METHODS}

#: Reference tetrahedron difference matrix (docs/spec.md §2.3); the paper prints
#: W[2, 2] = √3/√2 instead of √2/√3.
W_REGULAR = np.array(
    [[1.0, 0.5, 0.5], [0.0, np.sqrt(3) / 2, np.sqrt(3) / 6], [0.0, 0.0, np.sqrt(2) / np.sqrt(3)]]
)
W_PRINTED = W_REGULAR.copy()
W_PRINTED[2, 2] = np.sqrt(3) / np.sqrt(2)


def load_examples(path: str | Path | None = None) -> dict[str, Any]:
    """The examples file as ``{"heptahedra": {name: (7, 3) array}, "examples": {id: dict}}``.

    ``path``: a ``paper_examples.json``; ``None``: the one shipped in ``hepsmooth.data``.
    """
    if path is None:
        text = resources.files(EXAMPLES_PACKAGE).joinpath(EXAMPLES_RESOURCE).read_text("utf-8")
    else:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"examples file not found: {path} (pass --examples PATH to a "
                f"paper_examples.json, or leave it out for {EXAMPLES_PATH})"
            )
        text = path.read_text(encoding="utf-8")
    raw = json.loads(text)
    heptahedra = {k: np.asarray(v, dtype=np.float64) for k, v in raw["heptahedra"].items()}
    examples = {e["id"]: e for e in raw["examples"]}
    return {"heptahedra": heptahedra, "examples": examples}
