"""Entry point of the ``deductive-fold`` console script."""

import argparse
import importlib
import pkgutil
import signal
import sys

from .. import __version__
from ..errors import DeductiveFoldError

PROG = "deductive-fold"


class Parser(argparse.ArgumentParser):
    """Usage errors as one line and a hint, exit code 2 (not the whole usage)."""

    def error(self, message):
        message = " ".join(str(message).split())
        self.exit(2, f"{self.prog}: error: {message}\nhint: {self.prog} --help\n")


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is so that writers clean up as on
    Ctrl-C; ``main`` exits with 128 + the signal's number."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


def build_parser():
    parser = Parser(
        prog=PROG,
        description="Learn why (utility), how (operators) and what (motion) of cloth folding "
                    "from human demonstrations; plan deductively and explain.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    from .. import cli as cli_pkg
    for info in sorted(pkgutil.iter_modules(cli_pkg.__path__), key=lambda m: m.name):
        if info.name in ("main", "common", "options"):
            continue
        module = importlib.import_module(f"{cli_pkg.__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def _command(args):
    return getattr(args, "command", None) or ""


def _install_handlers():
    """SIGTERM and SIGHUP interrupt like Ctrl-C while the CLI runs; the old handlers."""
    old = {}
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            try:
                old[name] = signal.signal(getattr(signal, name), _raise_interrupted)
            except ValueError:        # not the main thread: leave the signals alone
                pass
    return old


def main(argv=None):
    old = _install_handlers()
    try:
        return _run(argv)
    finally:
        for name, handler in old.items():
            signal.signal(getattr(signal, name), handler)


def _run(argv):
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        rc = args.func(args)
    except DeductiveFoldError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"{PROG} {_command(args)}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        where = _command(args) if "args" in locals() else ""
        print(f"{PROG}{' ' + where if where else ''}: interrupted; nothing half-written was "
              "kept", file=sys.stderr)
        return 128 + getattr(exc, "signum", signal.SIGINT)
    except BrokenPipeError:
        return 0
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
