"""Command-line interface: ``flatpush <command> [options]``.

The CLI is thin: it parses arguments, calls the library and reports what it wrote. Each
command is a pair of functions, ``_add_<name>(subparsers)`` registering its options and
``cmd_<name>(args) -> int`` running it; :data:`COMMANDS` lists the registrars, so a new
command is one more pair and one more entry.

Exit codes: 0 on success, 2 for invalid input (including usage errors; the message is
printed as ``error: <message>`` on stderr, without a traceback), 1 for any other flatpush
error or a file that cannot be written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from . import __version__
from .errors import FlatpushError, InvalidInputError

__all__ = ["COMMANDS", "build_parser", "cmd_figures", "main"]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_INVALID_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors print ``error: ...`` and exit with code 2."""

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        self.exit(EXIT_INVALID_INPUT, f"error: {message}\n")


def cmd_figures(args: argparse.Namespace) -> int:
    """Write the paper's figures as PNG files and print each path written."""
    from .figures import make_figures

    for path in make_figures(args.output, names=args.only or None, dpi=args.dpi):
        print(path)
    return EXIT_OK


def _add_figures(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    from .figures import FIGURE_NAMES

    parser = subparsers.add_parser(
        "figures",
        help="write the paper's figures as PNG files",
        description="Recompute the figures of the paper (sections 2 to 4.2 and the appendices) and "
        "write them as PNG files: " + ", ".join(FIGURE_NAMES) + ".",
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        default="flatpush-figures",
        help="output directory, created if missing (default: %(default)s)",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        help="write only these figures (file names, with or without .png)",
    )
    parser.add_argument(
        "--dpi", type=int, default=130, help="resolution in dots per inch (default: %(default)s)"
    )
    parser.set_defaults(func=cmd_figures)


#: Registrars of the subcommands, in the order ``--help`` lists them.
COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [_add_figures]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = _Parser(
        prog="flatpush",
        description="Plan and execute pushing manipulation with differential flatness.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for register in COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        0 on success, 2 for invalid input, 1 for other failures.

    Examples
    --------
    >>> main(["figures", "--only", "nonexistent"])
    2
    """
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as exc:  # --help and --version (code 0) and usage errors (code 2)
        if exc.code is None:
            return EXIT_OK
        return exc.code if isinstance(exc.code, int) else EXIT_INVALID_INPUT
    try:
        return int(args.func(args))
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID_INPUT
    except FlatpushError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    raise SystemExit(main())
