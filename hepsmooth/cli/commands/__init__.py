"""One module per sub-command, in the order ``hepsmooth --help`` lists them.

Each has ``NAME`` (the command), ``HELP`` (its one-line help), ``add_arguments(parser)``
and ``run(args) -> int`` (the exit status). Importing them imports only the standard
library and the method table: each ``run`` imports what it needs.
"""

from . import (
    examples,
    generate,
    info,
    methods,
    quality,
    render,
    smooth,
    smooth_batch,
    surface,
    transform,
    warmup,
)

COMMANDS = (
    smooth,
    quality,
    info,
    transform,
    smooth_batch,
    surface,
    generate,
    render,
    methods,
    warmup,
    examples,
)

__all__ = ["COMMANDS"]
