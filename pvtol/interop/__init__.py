"""Adapters to other ecosystems, at the edge of the package (above simulation and controllers,
below the command line). Each module imports its ecosystem only when a function needs it, and
says which extra to install when it is missing:

- `pvtol.interop.control`: python-control (``pip install "pvtol[control]"``).
"""
