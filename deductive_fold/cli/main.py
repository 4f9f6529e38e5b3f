"""Entry point of the ``deductive-fold`` console script."""

import argparse
import importlib
import pkgutil
import sys

from .. import __version__
from ..errors import DeductiveFoldError


def build_parser():
    parser = argparse.ArgumentParser(
        prog="deductive-fold",
        description="Learn why (utility), how (operators) and what (motion) of cloth folding "
                    "from human demonstrations; plan deductively and explain.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    from .. import cli as cli_pkg
    for info in sorted(pkgutil.iter_modules(cli_pkg.__path__), key=lambda m: m.name):
        if info.name in ("main", "common"):
            continue
        module = importlib.import_module(f"{cli_pkg.__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except DeductiveFoldError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"deductive-fold {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"deductive-fold {args.command}: interrupted; nothing half-written was kept",
              file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
