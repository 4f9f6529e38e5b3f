"""The thin command line: parse, call the library, print.

Each module here that defines ``register(subparsers)`` adds its verbs; ``main`` finds
them, so a new stage adds a module without touching the others.
"""
