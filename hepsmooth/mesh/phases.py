"""The phases of mesh smoothing, their typed parameters, and the one run over them.

A method (:data:`hepsmooth.methods.METHODS`) names its phases; each phase here is one
:class:`Phase`: a name, a frozen dataclass of parameters holding their defaults, and
``run(state, parameters, log)``. A phase drives a *smoothing state* through the step API
that every driver's state offers (:class:`SmoothingState`: the in-process
:class:`~hepsmooth.mesh.loops.MeshState`, the Dask parts, the ``.pvtu`` pieces), so every
driver runs every phase with :func:`execute` and none has its own copy of a loop.
Adding a phase: docs/adding-a-phase.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

from ..elements import validation as v
from ..errors import InputError, input_checks
from ..methods import MESH_SIGMA, METHODS
from .loops import start_phase
from .options import shown_default
from .results import MeshHistory, Progress


def parameter(default: Any, check: Any, help: str, keyword: str | None = None,
              flag: str | None = None, metavar: str | None = None) -> Any:  # fmt: skip
    """A phase parameter: its default, its check (``check(value, keyword)``), its help and
    the keyword of :func:`hepsmooth.smooth_mesh` (and flag of ``hepsmooth smooth``) that
    sets it (default: the field's name)."""
    meta = {"check": check, "help": help, "keyword": keyword, "flag": flag, "metavar": metavar}
    return field(default=default, metadata=meta)


def _sigma() -> Any:
    return parameter(MESH_SIGMA, v.as_nonnegative, "GETMe scaling factor σ of both phases")


def _max_iter() -> Any:
    return parameter(10_000, v.as_count, "iteration limit of the simultaneous or Laplacian phase")


def _tol() -> Any:
    return parameter(1e-4, v.as_nonnegative, "stop when the mean quality improves by at most this")


@dataclass(frozen=True)
class SimultaneousParameters:
    """GETMe simultaneous (docs/spec.md §4 steps 1-3)."""

    sigma: float = _sigma()
    relaxation: float = parameter(1.0, v.as_fraction, "relaxation ρ of the simultaneous phase")
    max_iter: int = _max_iter()
    tol: float = _tol()
    eta: float = parameter(0.0, v.as_nonnegative, "averaging weights (1 - q)^η")


@dataclass(frozen=True)
class SequentialParameters:
    """GETMe sequential (docs/spec.md §4): the worst cell first."""

    sigma: float = _sigma()
    relaxation: float = parameter(
        0.01, v.as_fraction, "relaxation ρ of the sequential phase", "sequential_relaxation"
    )
    max_steps: int = parameter(1_000_000, v.as_count, "step limit of the sequential phase")
    #: 20 cycles of 100 steps without the minimum rising by more than this: measured to stop
    #: a distorted 12³ hexahedron block after ~2 000 steps (docs/decisions.md).
    tol: float = parameter(
        1e-3,
        v.as_nonnegative,
        "stop the sequential phase when its minimum quality has not risen by more than "
        "this in 20 cycles of 100 steps",
        "sequential_tol",
    )


@dataclass(frozen=True)
class LaplaceParameters:
    """The smart Laplacian (docs/spec.md §4)."""

    max_iter: int = _max_iter()
    tol: float = _tol()


def keyword_of(f: dataclasses.Field) -> str:
    """The ``smooth_mesh`` keyword of a parameter field."""
    return f.metadata["keyword"] or f.name


@dataclass
class PhaseResult:
    """What a phase did: iterations (simultaneous, Laplacian), sequential steps, whether
    its stop rule ended it (not its limit), the nodes the invalid-cell reset put back, and
    the phase's own report (``detail``: the untangling phase's ``UntangleResult``)."""

    iterations: int = 0
    steps: int = 0
    converged: bool = True
    resets: int = 0
    detail: Any = None

    def add(self, other: PhaseResult) -> None:
        self.iterations += other.iterations
        self.steps += other.steps
        self.converged = other.converged
        self.resets += other.resets


@dataclass
class Log:
    """Where a phase reports: the run's history and the caller's progress callback."""

    history: MeshHistory
    progress: Progress | None = None


class SmoothingState(Protocol):
    """The step API a phase drives (every driver's state offers it)."""

    def quality(self) -> tuple[float, float]:
        """``(mean, min)`` normalized quality of the cells now."""

    def begin_phase(self, iterated: bool) -> None:
        """A phase starts (``iterated``: simultaneous or Laplacian)."""

    def keep_best(self) -> None:
        """Remember the positions now as the best mesh."""

    def restore_best(self) -> None:
        """Go back to the best mesh remembered."""

    def cell_step(self, kernel: str, args: tuple) -> int:
        """Transform every cell with the per-type kernel ``kernel`` (its images and weights
        at each cell's nodes), move every free node to the weighted mean of its images, reset
        invalid cells; returns the nodes reset."""

    def laplace_step(self) -> int:
        """One smart-Laplacian sweep and the invalid-cell reset; returns the nodes reset."""

    def sequential(self, p: SequentialParameters, log: Log) -> tuple[int, bool]:
        """GETMe sequential; ``(steps, converged)``."""


class Phase:
    """One phase of mesh smoothing: ``name``, its ``Parameters`` dataclass, and :meth:`run`.

    Subclasses register themselves in :data:`PHASES` under ``name``; a *start phase*
    (``start = True``: untangling) in :data:`START_PHASES` instead: ``prepare`` runs it on
    the whole mesh before any driver splits it, and no method names it.
    """

    name: ClassVar[str]
    Parameters: ClassVar[type]
    start: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.start:
            START_PHASES[cls.name] = cls()
            return
        PHASES[cls.name] = cls()
        PHASE_PARAMETERS[cls.name] = tuple(
            keyword_of(f) for f in dataclasses.fields(cls.Parameters)
        )

    def run(self, state: SmoothingState, p: Any, log: Log) -> PhaseResult:
        raise NotImplementedError


#: The registered phases, ``{name: phase}``, and the ``smooth_mesh`` keywords each reads.
PHASES: dict[str, Phase] = {}
PHASE_PARAMETERS: dict[str, tuple[str, ...]] = {}
START_PHASES: dict[str, Phase] = {}


def iterate(state: SmoothingState, step, phase: str, max_iter: int, tol: float,
            log: Log, patience: int | None = None) -> PhaseResult:  # fmt: skip
    """Iterate ``step`` (docs/spec.md §4 termination): stop when the mean quality improves by
    ``<= tol`` (with ``patience``: when it has not risen more than ``tol`` above its best for
    ``patience`` iterations in a row) or after ``max_iter`` iterations; leave the best mesh
    (by mean quality, the start included) in ``state``."""
    start_phase(log.progress, phase)
    state.begin_phase(iterated=True)
    state.keep_best()
    best_mean = prev = state.quality()[0]
    stale = 0  # iterations since the mean last rose more than ``tol`` above its best
    out = PhaseResult(converged=False)
    while out.iterations < max_iter:
        out.resets += step()
        out.iterations += 1
        mean, minimum = state.quality()
        log.history.add(phase, out.iterations, mean, minimum)
        if log.progress is not None:
            log.progress(out.iterations, mean, minimum)
        rose = mean > best_mean + tol
        if mean > best_mean:
            best_mean = mean
            state.keep_best()
            log.history.keep()
        stale = 0 if rose else stale + 1
        if (mean - prev <= tol) if patience is None else (stale >= patience):
            out.converged = True
            break
        prev = mean
    state.restore_best()
    return out


class Simultaneous(Phase):
    """GETMe simultaneous: every cell takes its decomposition GETMe step, nodes averaged."""

    name = "simultaneous"
    Parameters = SimultaneousParameters

    def run(self, state: SmoothingState, p: SimultaneousParameters, log: Log) -> PhaseResult:
        args = (p.sigma, p.relaxation, p.eta)
        return iterate(state, lambda: state.cell_step("getme", args), self.name, p.max_iter,
                       p.tol, log)  # fmt: skip


class Laplace(Phase):
    """The smart Laplacian, the baseline."""

    name = "laplace"
    Parameters = LaplaceParameters

    def run(self, state: SmoothingState, p: LaplaceParameters, log: Log) -> PhaseResult:
        return iterate(state, state.laplace_step, self.name, p.max_iter, p.tol, log)


#: Iterations the plain Laplacian goes on without a new best mean: it does not optimise the
#: quality, whose mean may rise by less than ``tol`` for a while before it rises again
#: (Mesquite's sheared Shashkov quads: +2e-4 per iteration at first, the best mean at
#: iteration 109).
PLAIN_PATIENCE = 20


class Centroidal(Phase):
    """The plain Laplacian: every free node to the mean of its cells' vertex centroids at
    once, no quality test (invalid cells reset); stops ``PLAIN_PATIENCE`` iterations after
    the best mean quality, which it keeps."""

    name = "centroidal"
    Parameters = LaplaceParameters

    def run(self, state: SmoothingState, p: LaplaceParameters, log: Log) -> PhaseResult:
        return iterate(state, lambda: state.cell_step("centroid", ()), self.name, p.max_iter,
                       p.tol, log, patience=PLAIN_PATIENCE)  # fmt: skip


class Sequential(Phase):
    """GETMe sequential: the worst cell first."""

    name = "sequential"
    Parameters = SequentialParameters

    def run(self, state: SmoothingState, p: SequentialParameters, log: Log) -> PhaseResult:
        start_phase(log.progress, self.name)
        steps, converged = state.sequential(p, log)
        return PhaseResult(steps=steps, converged=converged)


def check_methods(methods: dict) -> None:
    """Every phase a method names is a registered phase (else ``ImportError``)."""
    unknown = sorted({p for m in methods.values() for p in m.phases} - set(PHASES))
    if unknown:
        raise ImportError(f"hepsmooth.methods names unknown phases {unknown}")


check_methods(METHODS)  # a method table entry naming a phase no driver runs: fail at import

#: Every phase keyword of ``smooth_mesh``, each once.
PHASE_KEYWORDS = tuple(dict.fromkeys(k for ks in PHASE_PARAMETERS.values() for k in ks))


@dataclass(frozen=True)
class Settings:
    """A method and the validated parameters of each of its phases."""

    method: str
    phases: dict[str, Any]

    def used(self) -> dict[str, Any]:
        """``{keyword: value}`` of the parameters the method's phases use, in phase order."""
        out: dict[str, Any] = {}
        for p in self.phases.values():
            for f in dataclasses.fields(p):
                out.setdefault(keyword_of(f), getattr(p, f.name))
        return out


@input_checks()  # the element layer's checks raise plain ValueError/TypeError
def settings(method: Any, given: dict[str, Any]) -> Settings:
    """The method's phase parameters from ``smooth_mesh``'s keywords ``given`` (None or
    missing: the phase's default); a keyword no phase of the method uses is an error."""
    from ..methods import MESH_METHODS

    method = v.as_choice(method, "method", MESH_METHODS)
    phases = METHODS[method].phases
    used = {k for name in phases for k in PHASE_PARAMETERS[name]}
    unused = [k for k in PHASE_KEYWORDS if given.get(k) is not None and k not in used]
    if unused:
        raise InputError(f"method {method!r} does not use {', '.join(unused)}")
    out = {}
    for name in phases:
        values = {}
        for f in dataclasses.fields(PHASES[name].Parameters):
            k = keyword_of(f)
            if given.get(k) is not None:
                values[f.name] = f.metadata["check"](given[k], k)
        out[name] = PHASES[name].Parameters(**values)
    return Settings(method, out)


def execute(s: Settings, state: SmoothingState, log: Log) -> PhaseResult:
    """Run the phases of ``s`` (its method's, in order) on ``state``, one after the other."""
    out = PhaseResult()
    for name, parameters in s.phases.items():
        out.add(PHASES[name].run(state, parameters, log))
    return out


def phase_flags() -> list[tuple[str, dict[str, Any]]]:
    """``[(flag, argparse keywords)]`` of every phase keyword (``--max-iter``, ...): default
    None (the phase's default, shown in the help), the type and help from its field."""
    out, seen = [], set()
    for phase in PHASES.values():
        for f in dataclasses.fields(phase.Parameters):
            k = keyword_of(f)
            if k in seen:
                continue
            seen.add(k)
            flag = f.metadata["flag"] or "--" + k.replace("_", "-")
            kind = int if isinstance(f.default, int) else float
            help = f"{f.metadata['help']} (default {shown_default(f.default)})"
            out.append((flag, {"type": kind, "default": None, "dest": k, "help": help}))
    return out


__all__ = [
    "PHASES",
    "LaplaceParameters",
    "Phase",
    "PhaseResult",
    "SequentialParameters",
    "Settings",
    "SimultaneousParameters",
    "execute",
    "settings",
]
