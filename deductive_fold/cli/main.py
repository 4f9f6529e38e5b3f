"""Entry point of the ``deductive-fold`` console script.

The verbs are listed in ``common.VERBS`` (grouped, in the order of the pipeline) with the
module that registers each. ``main`` imports only the module of the verb it runs, so
``--version`` and the top-level ``--help`` import no numerical library, and a verb's
``--help`` only its own module's. Usage errors are one line and a hint (exit 2); SIGTERM
and SIGHUP stop a run as Ctrl-C does (exit 128 + the signal's number).
"""

import argparse
import importlib
import pkgutil
import signal
import sys

from ..errors import DeductiveFoldError
from .common import VERBS, exit_code_lines

PACKAGE = __name__.rsplit(".", 1)[0]
PROG = "deductive-fold"
NOT_VERBS = ("main", "common", "options")      # CLI modules that register no verb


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


class _TopFormatter(argparse.RawDescriptionHelpFormatter):
    """Lists the verbs in VERBS' groups and order, not argparse's order of registration."""

    def _format_action(self, action):
        if not isinstance(action, argparse._SubParsersAction):
            return super()._format_action(action)
        lines = []
        for title, verbs in VERBS:
            lines.append(f"  {title}:")
            lines += [f"    {name:<21} {short}" for name, _, short in verbs]
        return "\n".join(lines) + "\n"


def _top_parser():
    from .. import __version__

    parser = Parser(
        prog=PROG, formatter_class=_TopFormatter,
        description="Learn why (utility), how (operators) and what (motion) of cloth folding "
                    "from human demonstrations; plan deductively and explain.\n\n"
                    "`deductive-fold COMMAND --help` describes a command, with examples.",
        epilog="exit codes:\n" + "\n".join(exit_code_lines()) + "\n\n"
               "Outputs go under outputs/ unless you name another place; a file you did not "
               "name is never replaced.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    sub.required = True
    return parser, sub


def _modules(names=None):
    """The CLI modules that register verbs: those of ``names`` (verb names), or all."""
    listed = {name: module for _, verbs in VERBS for name, module, _ in verbs}
    if names is not None and all(n in listed for n in names):
        return list(dict.fromkeys(listed[n] for n in names))
    found = [m.name for m in pkgutil.iter_modules(importlib.import_module(PACKAGE).__path__)
             if m.name not in NOT_VERBS]
    return list(dict.fromkeys(list(listed.values()) + sorted(found)))


def build_parser(verb=None):
    """The parser; with ``verb`` (a top-level verb name) only that verb's module is
    imported and the other verbs are placeholders (enough to list them)."""
    parser, sub = _top_parser()
    for module in _modules(None if verb is None else [verb] if verb else []):
        mod = importlib.import_module(f"{PACKAGE}.{module}")
        if hasattr(mod, "register"):
            mod.register(sub)
    for _, verbs in VERBS:
        for name, _, short in verbs:
            if name not in sub.choices:
                sub.add_parser(name, help=short, add_help=False)
    return parser


def _verb_of(argv):
    """The verb named on the command line (its first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), "")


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
        return _run(sys.argv[1:] if argv is None else [str(a) for a in argv])
    finally:
        for name, handler in old.items():
            signal.signal(getattr(signal, name), handler)


def _run(argv):
    verb = _verb_of(argv)
    try:
        parser = build_parser(verb)
        args = parser.parse_args(argv)
        if not hasattr(args, "func"):      # a placeholder: cannot happen for a listed verb
            parser.error(f"{args.command}: this command is not installed")
        rc = args.func(args)
    except DeductiveFoldError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"{PROG} {verb}: error: {msg}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        print(f"{PROG}{' ' + verb if verb else ''}: interrupted; nothing half-written was "
              "kept", file=sys.stderr)
        return 128 + getattr(exc, "signum", signal.SIGINT)
    except BrokenPipeError:
        return 0
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
