"""The study's inputs: seeded random sets, the σ and iteration settings, the runs to make.

Every random set is drawn from ``numpy.random.default_rng(seed)`` with the seeds of
:data:`SEEDS`, so the document is deterministic. Method names come from
:mod:`hepsmooth.methods`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import hepsmooth as hs
from hepsmooth.methods import METHODS, PAPER_METHODS
from hepsmooth.testing.samples import noisy_pyramids

#: The study measures the transformations themselves: ``hepsmooth.smooth`` without its
#: element untangling (docs/spec.md §3.1), as before that existed.
smooth = functools.partial(hs.smooth, untangle="off")

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = ROOT / "docs"
DOC_NAME = "regularization.md"
FIG_PREFIX = "regularization_"
COMMAND = "python -m tools.regularization"

#: Seeds of the random sets (numpy ``default_rng``).
SEEDS = {
    "noise": 1,
    "random_valid": 2,
    "noise_0.3": 3,
    "noise_0.4": 4,
    "random_valid_large": 5,
    "checks": 6,
}
NOISE = 0.2  # node noise standard deviation, × circumradius
STRESS_NOISE = (0.3, 0.4)
LARGE_FACTOR = 10  # the large random-valid stress set has LARGE_FACTOR × N elements
N_FULL, N_QUICK = 10000, 1000  # elements per main set

#: Decomposition GETMe, the transformation whose σ the study chooses.
DECOMPOSITION = "decomposition"
DECOMPOSITION_SIGMAS = (0.1, 0.3, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 20.0, 50.0)
PAPER_SIGMAS = (0.05, 0.1, 0.3, 1.0)
STRESS_SIGMAS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)
#: The σ of the earlier draft of the spec (docs/spec.md §6.2), the recommendation's baseline.
CURRENT_DEFAULT_SIGMA = 0.5
#: Largest loss in converged share on a stress set, against σ = 0.5, that the
#: recommended σ may have (percentage points).
STRESS_SLACK_PP = 0.1

DECOMPOSITION_MAX_ITER = 1000
PAPER_MAX_ITER = 300
F32_MAX_ITER = 300  # float32 without normalization: overflows long before
TOL = 1e-6
STALL_TOL = 1e-6  # a run "stalled" when one more step changes no measure by more
STAR_DIAGONAL = 1.0 - 1.0 / math.sqrt(3.0)  # |1/√3 - 1|: short diagonal = edge


def _equation(name: str) -> str:
    """``(1)`` ... ``(5)``: the paper's equation of ``name`` (``Method.defined_in``)."""
    return METHODS[name].defined_in.removeprefix("paper eq. ")


#: The paper's transformation (1), run in both orientations.
FACE_NORMAL = PAPER_METHODS[0]
#: (method, orientation, paper equation label) of the paper's runs of the main table.
PAPER_RUNS = (
    (FACE_NORMAL, "consistent", _equation(FACE_NORMAL)),
    (FACE_NORMAL, "paper", _equation(FACE_NORMAL)),
    *((m, "consistent", _equation(m)) for m in PAPER_METHODS[1:]),
)
PAPER_RUN_METHODS = tuple(dict.fromkeys(m for m, _, _ in PAPER_RUNS))
MEASURES = hs.Regularity._fields
MEASURE_LABELS = ("base edge CV", "short diag CV", "lateral CV", "diag ratio", "planarity",
                  "apex offset")  # fmt: skip
SETS = ("noise", "random_valid")
SET_LABELS = {"noise": "noise 0.2", "random_valid": "random valid"}


@dataclass
class Config:
    """What to run: N per main set, the σ lists, the paper's methods and their max_iter."""

    n: int = N_FULL
    quick: bool = False
    decomposition_sigmas: tuple[float, ...] = DECOMPOSITION_SIGMAS
    paper_sigmas: tuple[float, ...] = PAPER_SIGMAS
    stress_sigmas: tuple[float, ...] = STRESS_SIGMAS
    paper_max_iter: int = PAPER_MAX_ITER
    paper_methods: tuple[str, ...] = PAPER_RUN_METHODS

    def __post_init__(self) -> None:
        """Add the baseline σ = 0.5 to the stress σ (the recommendation compares with it)."""
        if CURRENT_DEFAULT_SIGMA not in self.stress_sigmas:  # the baseline of the advice
            self.stress_sigmas = (CURRENT_DEFAULT_SIGMA, *self.stress_sigmas)


# --------------------------------------------------------------------------- sets


def noise_set(n: int, seed: int, amplitude: float = NOISE) -> np.ndarray:
    """Regular hexagonal pyramid (circumradius 1, height 1) + i.i.d. Gaussian node noise."""
    return noisy_pyramids(n, noise=amplitude, n=6, seed=seed)


def _random_candidates(rng: np.random.Generator, m: int) -> np.ndarray:
    """``m`` random star-shaped heptahedra (not yet filtered for validity)."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, (m, 6)), axis=1)
    radii = rng.uniform(0.5, 1.5, (m, 6))
    X = np.zeros((m, 7, 3))
    X[:, :6, 0] = radii * np.cos(angles)
    X[:, :6, 1] = radii * np.sin(angles)
    X[:, :6, 2] = rng.normal(0.0, 0.05, (m, 6))
    X[:, 6, :2] = rng.normal(0.0, 0.3, (m, 2))
    X[:, 6, 2] = rng.uniform(0.3, 2.0, m)
    return X


def random_valid_set(n: int, seed: int) -> np.ndarray:
    """``n`` random elements whose every BDAMe tet is positive (``hepsmooth.valid``).

    Base nodes at sorted uniform angles with radii U(0.5, 1.5) and z ~ N(0, 0.05),
    apex at xy ~ N(0, 0.3), height U(0.3, 2); candidates failing ``valid`` are dropped.
    """
    rng = np.random.default_rng(seed)
    parts, count = [], 0
    while count < n:
        X = _random_candidates(rng, 2 * n)
        X = X[hs.valid(X)]
        parts.append(X)
        count += X.shape[0]
    return np.concatenate(parts)[:n]


def acceptance_rate(seed: int, m: int = 20000) -> float:
    """Share of random candidates that pass ``hepsmooth.valid``."""
    return float(hs.valid(_random_candidates(np.random.default_rng(seed), m)).mean())


def main_sets(n: int) -> dict[str, np.ndarray]:
    """The two main sets of ``n`` elements: ``noise`` (0.2) and ``random_valid``."""
    return {"noise": noise_set(n, SEEDS["noise"]),
            "random_valid": random_valid_set(n, SEEDS["random_valid"])}  # fmt: skip


def stress_sets(n: int) -> dict[str, np.ndarray]:
    """Noise 0.3 and 0.4 (``n`` each) and random valid × :data:`LARGE_FACTOR`, by label."""
    sets = {f"noise {a:g}": noise_set(n, SEEDS[f"noise_{a:g}"], a) for a in STRESS_NOISE}
    sets[f"random valid ×{LARGE_FACTOR}"] = random_valid_set(
        LARGE_FACTOR * n, SEEDS["random_valid_large"]
    )
    return sets
