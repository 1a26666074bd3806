"""TEMPORARY stand-in for ``planners.spatial`` until the spatial helper's module lands on main.

Nearest neighbour for the "Christofides" tour and plain 2-opt for the local search: enough to
exercise the analytical model's plumbing in tests, not a spatial solver.
"""

from __future__ import annotations


class StandInSolver:
    def christofides(self, dist, *, closed):
        n = dist.shape[0]
        order, left = [0], set(range(1, n))
        while left:
            cur = order[-1]
            nxt = min(left, key=lambda j: dist[cur, j])
            order.append(nxt)
            left.remove(nxt)
        return order

    def local_search(self, dist, order, *, closed, seed):
        order = list(order)
        n = len(order)
        improved = True
        while improved:
            improved = False
            for i in range(1, n - 1):
                for j in range(i + 1, n):
                    a, b = order[i - 1], order[i]
                    c = order[j]
                    d = order[(j + 1) % n] if (closed or j + 1 < n) else None
                    old = dist[a, b] + (dist[c, d] if d is not None else 0.0)
                    new = dist[a, c] + (dist[b, d] if d is not None else 0.0)
                    if new < old - 1e-10:
                        order[i : j + 1] = order[i : j + 1][::-1]
                        improved = True
        return order


def solver():
    """None (the AM's default, ``planners.spatial``) once that module exists, else the stand-in."""
    try:
        import planners.spatial  # noqa: F401
    except ImportError:
        return StandInSolver()
    return None
