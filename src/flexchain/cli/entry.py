"""The ``flexchain`` console script and ``python -m flexchain``: the command line, interruptible.

Importing the command line (NumPy, SciPy, Pinocchio) takes a second or two; these entry points
import nothing else until they run, and a Ctrl-C that arrives meanwhile ends the command with
status 130 and a one-line message instead of a traceback.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

__all__ = ["main", "module_main"]

_INTERRUPTED = "flexchain: interrupted (Ctrl-C) while starting: nothing was done"


def _command_line() -> Callable[[Sequence[str] | None], int] | None:
    """:func:`flexchain.cli.main.main`, or None when Ctrl-C came during its import.

    While it imports, a Ctrl-C is only noted: raised inside an extension module's import
    (NumPy's C core importing ``datetime``) a KeyboardInterrupt comes out as an ImportError
    with a traceback. The import then finishes, and nothing is run."""
    interrupted: list[int] = []
    try:
        previous = signal.signal(signal.SIGINT, lambda number, frame: interrupted.append(number))
    except ValueError:                  # not the main thread: signals go to the main one
        previous = None
    try:
        from flexchain.cli.main import main as run
    except KeyboardInterrupt:           # a Ctrl-C before the handler was set
        interrupted.append(signal.SIGINT)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if interrupted:
        print(_INTERRUPTED, file=sys.stderr)
        return None
    return run


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line (:func:`flexchain.cli.main.main`); returns the exit status."""
    run = _command_line()
    if run is None:
        return 130
    try:
        return run(argv)
    except KeyboardInterrupt:         # while the arguments are parsed, before any command runs
        print(_INTERRUPTED, file=sys.stderr)
        return 130


def _forget_the_interrupt() -> None:
    """Clear CPython's record of a KeyboardInterrupt that left a nested evaluation.

    CPython's ``-m`` runner exits by SIGINT, whatever the status asked for, when a
    KeyboardInterrupt left a nested interpreter call (an extension module's import runs some)
    even though the program caught it. Each top-level evaluation clears that record: run an
    empty one.
    """
    if sys.implementation.name != "cpython":  # pragma: no cover
        return
    import ctypes

    ctypes.pythonapi.PyRun_SimpleString(b"")


def module_main() -> NoReturn:
    """``python -m flexchain``: :func:`main`, then exit with its status (130 after a Ctrl-C
    while starting, as from the console script)."""
    status = main()
    if status == 130:
        _forget_the_interrupt()
    sys.exit(status)
