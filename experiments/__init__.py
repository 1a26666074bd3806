"""Experiment suites (E1, E2), the ``gat-sim`` command line, plots and tables."""
