"""Command-line interface ``rmin-pin``: a thin layer over the library.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the
parsed arguments, returning an exit code). Modules are discovered automatically.

Exit codes: 0 success; 2 an input error (a bad option value, an unphysical design
parameter, a malformed file, a work estimate above its bound without ``--force``: one
line on stderr naming it, no usage block); 3 a domain failure (no equilibrium, outside
the workspace, a solver that did not converge, a singular configuration, a state whose
dynamics overflow, an impact that cannot be set up or whose motors saturate: one line);
130 interrupted by Ctrl-C (one line, no traceback); 141 stdout closed by its reader
(``rmin-pin gsm ... | head``: nothing printed); 1 an unexpected error (one line naming
the exception). ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import sys
import warnings
from pathlib import Path
from typing import Any

from rmin_pin.cli._figure_args import figure_block
from rmin_pin.errors import (
    ClosureError,
    ConvergenceError,
    ImpactSetupError,
    LinkCollisionError,
    NoEquilibriumError,
    NumericalError,
    RMinError,
    SingularityError,
    WorkspaceError,
)
from rmin_pin.files import OutputError, directory_lock, output_directory

__all__ = ["main", "build_parser", "EXIT_INPUT", "EXIT_DOMAIN", "EXIT_INTERRUPT", "EXIT_PIPE",
           "one_line"]  # fmt: skip

EXIT_UNEXPECTED = 1  #: a bug: an exception the package does not raise on purpose
EXIT_INPUT = 2  #: bad input (argparse's own code for usage errors)
EXIT_DOMAIN = 3  #: the model has no answer for this input
EXIT_INTERRUPT = 130  #: Ctrl-C (128 + SIGINT), as a shell reports it
EXIT_PIPE = 141  #: stdout closed by its reader (128 + SIGPIPE), as a shell reports it
#: Longest error line printed [characters]; a longer message is cut, saying so.
MAX_MESSAGE = 400
_DOMAIN_ERRORS = (
    ClosureError,
    ConvergenceError,
    NoEquilibriumError,
    NumericalError,
    SingularityError,
    WorkspaceError,
    ImpactSetupError,
    LinkCollisionError,
)


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` once: not after a help that states its default already,
    nor for options without a value or whose default is None (the help says what
    happens then)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        silent = action.default is None or action.default is False or action.default == []
        if silent or action.default == argparse.SUPPRESS or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser that reads ``-1e-3`` as a negative number, not as an option, and
    reports a usage error as one line (``rmin-pin CMD: error: ...``, exit code 2)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message: str):
        print(f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)",
              file=sys.stderr)  # fmt: skip
        raise SystemExit(EXIT_INPUT)


def one_line(text: str) -> str:
    """``text`` as one line: whitespace runs joined, a clause repeated after ``": "``
    kept once, cut at :data:`MAX_MESSAGE` characters."""
    clauses: list[str] = []
    for clause in " ".join(text.split()).split(": "):
        if clause not in clauses:
            clauses.append(clause)
    line = ": ".join(clauses)
    if len(line) > MAX_MESSAGE:
        line = line[: MAX_MESSAGE - 30].rstrip() + " ... (message cut; --debug)"
    return line


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("rmin_pin")
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "0+unknown"


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked (importing
    :mod:`importlib.metadata` is a cost every other run would pay)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show program's version number and exit") -> None:  # fmt: skip
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        parser.exit(message=f"rmin-pin {_version()}\n")


def command_modules() -> list[str]:
    """The sub-command modules of this package (``impact_campaign`` for
    ``rmin-pin impact-campaign``), sorted."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``rmin-pin`` parser: every sub-command, or only ``command`` (a name of
    :func:`command_modules` with ``-`` for ``_``; a run imports only its own module)."""
    parser = _Parser(
        prog="rmin-pin",
        description="R-Min robot and five-bar: statics, workspace, dynamics, control, "
        "stiffness, impacts (SI units, radians).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    names = command_modules()
    own = None if command is None else command.replace("-", "_")
    for name in [own] if own in names else names:
        module = importlib.import_module(f"{__name__}.{name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rmin-pin`` console script (exit codes: module docstring)."""
    from rmin_pin.cli._mechanism_args import mechanism_refusal

    argv = sys.argv[1:] if argv is None else list(argv)
    rest = [a for a in argv if a != "--debug"]
    refusal = mechanism_refusal(rest)
    if refusal is not None:
        print(f"rmin-pin {rest[0]}: error: {refusal}", file=sys.stderr)
        return EXIT_INPUT
    command = next((a for a in rest if not a.startswith("-")), None)
    parser = build_parser(command)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2, one line)
        return int(exc.code or 0) if isinstance(exc.code, int) else EXIT_INPUT
    formatwarning = warnings.formatwarning
    warnings.formatwarning = _warning_line(args.command)  # restored below
    try:
        code = _run(args)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return code
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"rmin-pin {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPT
    except BrokenPipeError:  # `rmin-pin gsm ... | head`: the reader has all it wants
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # no second error at exit's flush
        except (OSError, ValueError):  # a stdout without a file descriptor
            pass
        return EXIT_PIPE
    except (RMinError, ValueError, TypeError, OSError) as exc:
        if args.debug:
            raise
        code = EXIT_DOMAIN if isinstance(exc, _DOMAIN_ERRORS) else EXIT_INPUT
        _error(args, str(exc) or type(exc).__name__)
        return code
    except Exception as exc:  # a bug: still one line, the traceback with --debug
        if args.debug:
            raise
        _error(args, f"unexpected {type(exc).__name__}: {exc} (please report it; --debug "
               "shows the traceback)")  # fmt: skip
        return EXIT_UNEXPECTED
    finally:
        warnings.formatwarning = formatwarning


def _warning_line(command: str):
    """``warnings.formatwarning`` of a command: ``rmin-pin CMD: warning: ...``, one line
    (no source line of the library)."""

    def format_warning(message, category, filename, lineno, line=None) -> str:
        return f"rmin-pin {command}: warning: {one_line(str(message))}\n"

    return format_warning


def _error(args: argparse.Namespace, message: str) -> None:
    print(f"rmin-pin {args.command}: error: {one_line(message)}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    out: Any = getattr(args, "out", None)  # argparse: str, Path or None
    folder = args.command != "design" and isinstance(out, str | Path)
    if folder and Path(out).exists():
        output_directory(out)  # an existing file where a folder is needed
    html = getattr(args, "html", None)
    if isinstance(html, str) and Path(html).is_dir():
        raise OutputError(f"--html {html}: is a folder, expected a file name")
    with figure_block(args):
        if folder:  # locked before the first write, whether it existed or not
            with directory_lock(out):  # two runs never write into one folder
                return int(args.func(args) or 0)
        return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
