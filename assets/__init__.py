"""MJCF assets of gat-sim, installed as the package data ``gat_sim.assets``.

Use :func:`gat_sim.paths.mjcf_path` to locate a file; never build paths from ``__file__``.
"""
