"""Candidate generators of GAT (the "NN" of Algorithm 1).

:mod:`planners.generators.base` defines the :class:`~planners.generators.base.Generator`
protocol and the AM's :class:`~planners.generators.base.Feedback`;
:mod:`planners.generators.nn` is the offline numpy network (pretrained weights in
``planners/data/nn_generator.npz``, trained by :mod:`planners.generators.train`).
"""
