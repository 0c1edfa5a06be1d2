"""Paper §6: the energy along iterates of (2) on S6 and its "changing cost"."""

from __future__ import annotations

import numpy as np

import hepsmooth as hs

from ..geometry import energy_iterates
from ..rows import options, row, section


def s6(ex: dict, E: dict) -> dict:
    """§6: energies and changing cost along four iterates of (2) on S6, printed centre."""
    H = E["S6"]
    c = np.asarray(ex["center"], dtype=np.float64)
    e = energy_iterates(H, c)
    e2 = energy_iterates(H, c, sigma=0.2)

    def scan_e(o: str, s: str) -> list[float]:
        """The energies under another option set."""
        return energy_iterates(H, c, orientation=o, scaling=s)

    rows = [
        row(
            "energy, steps 1-4",
            ex["printed_energies"],
            e,
            1e-4,
            digits=4,
            scan=scan_e,
        ),
        row(
            "changing cost |f_k - f_(k+1)|",
            ex["printed_changes"],
            np.abs(np.diff(e)),
            1e-4,
            digits=4,
            scan=lambda o, s: np.abs(np.diff(scan_e(o, s))),
        ),
        row(
            "changing cost with σ = 0.2",
            ex["printed_changes"],
            np.abs(np.diff(e2)),
            1e-4,
            digits=4,
            note="Closest found: same trend and magnitude, not the printed digits.",
        ),
    ]
    return section(
        "S6",
        "§6",
        "Energy along iterates of (2)",
        options("S6", 2, extra="BDAMe centre (2.5, 4, 5) as printed; tolerance ±1e-4"),
        rows,
        notes=_notes(ex, H, c),
    )


def _notes(ex: dict, H: np.ndarray, c: np.ndarray) -> list[str]:
    """The energy with the other BDAMe centres, and the iterates in consistent orientation."""
    others = {
        "base vertex centroid": float(hs.energy(H)),
        "least-squares diagonal point": float(hs.energy(H, center="diagonals")),
    }
    return [
        "Initial energy with the other BDAMe centres: "
        + ", ".join(f"{k} {v:.4f}" for k, v in others.items())
        + f" (paper: {ex['printed_energies'][0]:g}).",
        "In `consistent` orientation (2) moves the apex away from the base and the energy "
        "decreases instead: "
        + ", ".join(f"{v:.4f}" for v in energy_iterates(H, c, orientation="consistent"))
        + ".",
    ]
