"""The ``pvtol`` command line (argparse, standard library only): see ``pvtol.cli.main``.

The entry point is ``pvtol.cli.main:main``; this package does not import it, so that
``python -m pvtol.cli.main`` runs without a double import. Nothing here imports more than the
standard library: the command line's start-up stays small and interruptible.
"""

#: exit status of a usage error (bad input), of Ctrl-C (128 + SIGINT), of a closed output pipe (128 + SIGPIPE)
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141
