"""The ``pvtol`` command line (argparse, standard library only): see :mod:`pvtol.cli.main`.

The entry point is ``pvtol.cli.main:main``; this package does not import it, so that
``python -m pvtol.cli.main`` runs without a double import.
"""
