"""Analyses over batched simulation: closed forms, the paper's section 5, checks of its claims.

Import the modules directly: ``pvtol.analysis.closed_form``, ``pvtol.analysis.reproduce``.
"""
