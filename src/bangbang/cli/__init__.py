"""Command-line front end: ``bangbang solve …``.  ``main(argv)`` returns the exit code.

Exit codes: 0 solved and certified; 1 not converged or not certified (or a solve that could
not be carried out); 2 bad input.  The layers: :mod:`.parser` reads the command line,
:mod:`.commands` calls the library, :mod:`.render` writes what the user sees.
"""

from __future__ import annotations

import functools
import sys

from ..core.errors import InputError, SolveError
from ..core.threads import owned_blas_threads

__all__ = ["main", "run"]


def _error(message: object) -> None:
    print(f"bangbang: error: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code (never calls ``sys.exit``).

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 solved and certified; 1 not converged, not certified, or the solve raised
        ``SolveError``; 2 bad input (one line on stderr).
    """
    import warnings

    # numpy's RuntimeWarnings (overflow in a product on the way to a refused scale, an
    # invalid value in a discarded start) are no news to a user: the outcome says what
    # happened, in one line
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return _main(argv)


@functools.cache
def _parser():
    """The argument parser, built once per process (3 ms of every in-process call)."""
    from .parser import build_parser

    return build_parser()


def _main(argv: list[str] | None) -> int:
    from .commands import COMMANDS, EXIT_BAD_INPUT, EXIT_FAILED
    from .parser import UsageError

    parser = _parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_BAD_INPUT
        if getattr(args, "step", 1.0) > 1:
            raise InputError(f"`--step` (ρ) must be in (0, 1], got {args.step}")
        with owned_blas_threads():  # the commands' small-matrix work, single-threaded
            return COMMANDS[args.command](args)
    except SystemExit as exc:  # --help and --version
        return int(exc.code or 0)
    except (UsageError, InputError) as exc:
        _error(exc)
        return EXIT_BAD_INPUT
    except SolveError as exc:  # the library could not carry the solve out: a failure, not a bug
        _error(exc)
        return EXIT_FAILED


def run() -> None:
    """Console-script entry point."""
    try:
        code = main()
        if sys.stdout is not None:  # None when started with stdout closed (`>&-`)
            sys.stdout.flush()
    except BrokenPipeError:  # the reader went away (`bangbang … | head`): not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    sys.exit(code)
