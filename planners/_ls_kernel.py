"""Inner loop of :mod:`planners.local_search`: one source for the reference and the compiled path.

Every function here is written in the subset of Python that numba compiles (scalars, indexing,
slicing, ``len``, no objects), over flat sequences:

* ``d``: the m×m distance matrix flattened row-major, ``d[a * m + b]``;
* ``tour`` / ``pos``: node at each position / position of each node;
* ``neigh``: K nearest neighbours per node, ``neigh[v * k_near + r]`` (rows of nodes ≥ n unused),
  and ``dn`` their distances, ``dn[v * k_near + r] = d[v * m + neigh[v * k_near + r]]``
  (contiguous, so the scan of a neighbour list does not touch the matrix);
* ``queue`` / ``active`` / ``state``: the don't-look-bit stack (capacity m), its flags,
  ``state[0]`` its height, and ``state[1]`` the improving moves left (negative: no limit; the
  search stops when it reaches 0);
* ``kicks``: pre-drawn kicks, three integers each (start position p0, then two cut offsets
  1 ≤ i < j ≤ m - 2).

:mod:`planners.local_search` calls them as plain Python on lists (the reference path, no extra
dependency), or, when numba is installed, a copy of this module whose functions are compiled
with ``numba.njit``. Both run the same operations on the same IEEE doubles in the same order
(additions and comparisons only; numba's default keeps Python's integer ``%``), so they return
the same tour.

Fixed edge: (f1, f2), never removed (the open path's dummy-start edge; -1, -1 when closed).
"""

from __future__ import annotations

#: Names compiled by the numba backend (all functions of this module).
KERNEL_FUNCTIONS = (
    "reverse_positions",
    "exchange",
    "push",
    "is_fixed",
    "inside",
    "try_two_opt",
    "try_move_end",
    "try_or_opt",
    "descend",
    "cycle_length",
    "run",
)


def reverse_positions(tour, pos, m, i, j):
    """Reverses the path at positions i → ... → j (successor order), or its shorter complement."""
    length = (j - i) % m + 1
    if 2 * length > m:
        new_i = (j + 1) % m
        j = (i - 1 + m) % m
        i = new_i
        length = m - length
    for _ in range(length // 2):
        a = tour[i]
        b = tour[j]
        tour[i] = b
        pos[b] = i
        tour[j] = a
        pos[a] = j
        i += 1
        if i == m:
            i = 0
        j -= 1
        if j < 0:
            j = m - 1


def exchange(tour, pos, m, x1, x2, y1, y2):
    """2-opt: edges (x1,x2), (y1,y2) → (x1,y1), (x2,y2); x2 follows x1 and y2 follows y1 in one
    orientation of the cycle."""
    p = pos[x1] + 1
    if p == m:
        p = 0
    if tour[p] == x2:
        reverse_positions(tour, pos, m, pos[x2], pos[y1])
    else:
        reverse_positions(tour, pos, m, pos[x1], pos[y2])


def push(queue, active, state, v):
    """Queues node v (clears its don't-look bit) unless it is queued already."""
    if active[v] == 0:
        active[v] = 1
        queue[state[0]] = v
        state[0] += 1


def is_fixed(u, v, f1, f2):
    return (u == f1 and v == f2) or (u == f2 and v == f1)


def inside(p, ps1, seg_len, m):
    """Whether position p lies in the seg_len positions from ps1 (cyclically)."""
    x = p - ps1
    if x < 0:
        x += m
    return x < seg_len


def try_two_opt(d, m, tour, pos, neigh, dn, k_near, f1, f2, dummy, eps, queue, active, state, t1):
    """First improving 2-opt move from t1 over its neighbours; returns its (negative) delta or 0."""
    r1 = t1 * m
    p1 = pos[t1]
    for direction in range(2):
        forward = direction == 0
        if forward:
            t2 = tour[p1 + 1 if p1 + 1 < m else 0]
        else:
            t2 = tour[p1 - 1 if p1 > 0 else m - 1]
        if is_fixed(t1, t2, f1, f2):
            continue
        d12 = d[r1 + t2]
        r2 = t2 * m
        for r in range(k_near):
            t3 = neigh[t1 * k_near + r]
            d13 = dn[t1 * k_near + r]
            if d12 - d13 <= eps and t2 != dummy:
                break  # Neighbours are sorted: no later t3 passes the gain criterion.
            p3 = pos[t3]
            if forward:
                t4 = tour[p3 + 1 if p3 + 1 < m else 0]
            else:
                t4 = tour[p3 - 1 if p3 > 0 else m - 1]
            if t3 == t2 or t4 == t1 or is_fixed(t3, t4, f1, f2):
                continue
            delta = d13 + d[r2 + t4] - d12 - d[t3 * m + t4]
            if delta < -eps:
                if forward:
                    exchange(tour, pos, m, t1, t2, t3, t4)
                else:
                    exchange(tour, pos, m, t2, t1, t4, t3)
                push(queue, active, state, t1)
                push(queue, active, state, t2)
                push(queue, active, state, t3)
                push(queue, active, state, t4)
                return delta
    return 0.0


def try_move_end(d, m, tour, pos, f1, f2, dummy, eps, queue, active, state):
    """Best 2-opt move at the dummy node (open paths): a new free end, scanning every node.

    Removing the dummy's free edge (dummy, e) and a path edge (t3, t4) and adding (dummy, t3),
    (e, t4) makes t3 the new end: delta = d(e, t4) - d(t3, t4).
    """
    for direction in range(2):
        forward = direction == 0
        pd = pos[dummy]
        if forward:
            e = tour[pd + 1 if pd + 1 < m else 0]
        else:
            e = tour[pd - 1 if pd > 0 else m - 1]
        if is_fixed(dummy, e, f1, f2):
            continue
        re = e * m
        best = -eps
        best_t3 = -1
        best_t4 = -1
        for t3 in range(m):
            if t3 == dummy or t3 == e:
                continue
            p3 = pos[t3]
            if forward:
                t4 = tour[p3 + 1 if p3 + 1 < m else 0]
            else:
                t4 = tour[p3 - 1 if p3 > 0 else m - 1]
            if t4 == dummy or is_fixed(t3, t4, f1, f2):
                continue
            delta = d[re + t4] - d[t3 * m + t4]
            if delta < best:
                best = delta
                best_t3 = t3
                best_t4 = t4
        if best_t3 >= 0:
            if forward:
                exchange(tour, pos, m, dummy, e, best_t3, best_t4)
            else:
                exchange(tour, pos, m, e, dummy, best_t4, best_t3)
            push(queue, active, state, dummy)
            push(queue, active, state, e)
            push(queue, active, state, best_t3)
            push(queue, active, state, best_t4)
            return best
    return 0.0


def try_or_opt(
    d, m, tour, pos, neigh, dn, k_near, f1, f2, eps, max_segment, queue, active, state, t1
):
    """First improving Or-opt move of a segment (1..max_segment nodes) with t1 at one end."""
    p1 = pos[t1]
    top = max_segment if max_segment < m - 3 else m - 3
    for seg_len in range(1, top + 1):
        for end in range(2 if seg_len > 1 else 1):
            # Segment s1 → ... → s2 in successor order, with t1 first (end 0) or last (end 1).
            ps1 = p1 if end == 0 else p1 - seg_len + 1
            if ps1 < 0:
                ps1 += m
            ps2 = ps1 + seg_len - 1
            if ps2 >= m:
                ps2 -= m
            s1 = tour[ps1]
            s2 = tour[ps2]
            a = tour[ps1 - 1 if ps1 > 0 else m - 1]
            b = tour[ps2 + 1 if ps2 + 1 < m else 0]
            if is_fixed(a, s1, f1, f2) or is_fixed(s2, b, f1, f2):
                continue
            g_remove = d[a * m + s1] + d[s2 * m + b] - d[a * m + b]
            if g_remove <= eps:
                continue
            rs1 = s1 * m
            rs2 = s2 * m
            for r in range(k_near):
                if dn[t1 * k_near + r] >= g_remove:
                    break
                c = neigh[t1 * k_near + r]
                pc = pos[c]
                if inside(pc, ps1, seg_len, m):
                    continue
                # Insertion edges (p, q), q = succ(p), at c; those next to the segment are
                # excluded because s1 / s2 are inside it.
                for side in range(2):
                    if side == 0:
                        p = c
                        q = tour[pc + 1 if pc + 1 < m else 0]
                    else:
                        p = tour[pc - 1 if pc > 0 else m - 1]
                        q = c
                    if inside(pos[p], ps1, seg_len, m) or inside(pos[q], ps1, seg_len, m):
                        continue
                    if is_fixed(p, q, f1, f2):
                        continue
                    dpq = d[p * m + q]
                    delta_rev = d[rs2 + p] + d[rs1 + q] - dpq - g_remove  # p s2 .. s1 q
                    delta_fwd = d[rs1 + p] + d[rs2 + q] - dpq - g_remove  # p s1 .. s2 q
                    if delta_rev < -eps or delta_fwd < -eps:
                        rev = delta_rev <= delta_fwd
                        # a s1..s2 b ... p q → a p ... b s2..s1 q → a b ... p s2..s1 q
                        # [→ a b ... p s1..s2 q]
                        exchange(tour, pos, m, a, s1, p, q)
                        exchange(tour, pos, m, a, p, b, s2)
                        if not rev:
                            exchange(tour, pos, m, p, s2, s1, q)
                        push(queue, active, state, a)
                        push(queue, active, state, b)
                        push(queue, active, state, s1)
                        push(queue, active, state, s2)
                        push(queue, active, state, p)
                        push(queue, active, state, q)
                        return delta_rev if rev else delta_fwd
    return 0.0


def descend(
    d, m, tour, pos, neigh, dn, k_near, f1, f2, dummy, eps, max_segment, queue, active, state
):
    """2-opt + Or-opt from the queued nodes until none improves or the move budget
    ``state[1]`` is spent; returns the total delta."""
    total = 0.0
    while state[0] > 0:
        if state[1] == 0:
            break
        state[0] -= 1
        t1 = queue[state[0]]
        active[t1] = 0
        while True:
            if t1 == dummy:
                delta = try_move_end(d, m, tour, pos, f1, f2, dummy, eps, queue, active, state)
            else:
                delta = try_two_opt(
                    d, m, tour, pos, neigh, dn, k_near, f1, f2, dummy, eps, queue, active, state, t1
                )
                if delta == 0.0:
                    delta = try_or_opt(
                        d, m, tour, pos, neigh, dn, k_near, f1, f2, eps, max_segment, queue,
                        active, state, t1,
                    )  # fmt: skip
            if delta == 0.0:
                break
            total += delta
            if state[1] > 0:
                state[1] -= 1
                if state[1] == 0:
                    break
    return total


def cycle_length(d, m, tour):
    """Length of the closed cycle ``tour`` (m nodes)."""
    total = 0.0
    for i in range(m - 1):
        total += d[tour[i] * m + tour[i + 1]]
    return total + d[tour[m - 1] * m + tour[0]]


def run(
    d, m, tour, pos, neigh, dn, k_near, f1, f2, dummy, eps, max_segment, kicks, n_kicks,
    queue, active, state,
):  # fmt: skip
    """First descent, then ``n_kicks`` segment-swap kicks, each followed by a descent from its
    six end nodes and kept if the tour is no longer; stops early when the move budget
    ``state[1]`` is spent. Works in place on ``tour`` / ``pos``; returns the number of kicks
    kept."""
    for i in range(m):
        push(queue, active, state, tour[i])
    descend(
        d, m, tour, pos, neigh, dn, k_near, f1, f2, dummy, eps, max_segment, queue, active, state
    )
    cur = cycle_length(d, m, tour)
    kept = 0
    saved_tour = tour.copy()
    saved_pos = pos.copy()
    for r in range(n_kicks):
        if state[1] == 0:
            break
        p0 = kicks[3 * r]
        i = kicks[3 * r + 1]
        j = kicks[3 * r + 2]
        # Positions p0 | p0+1 .. p0+i | p0+i+1 .. p0+j | p0+j+1: swap the second and third
        # blocks (A B C D → A C B D); removed a0-a1, b0-b1, c0-c1.
        a0 = tour[p0]
        a1 = tour[(p0 + 1) % m]
        b0 = tour[(p0 + i) % m]
        b1 = tour[(p0 + i + 1) % m]
        c0 = tour[(p0 + j) % m]
        c1 = tour[(p0 + j + 1) % m]  # j + 1 ≤ m - 1: six positions, three distinct edges.
        if is_fixed(a0, a1, f1, f2) or is_fixed(b0, b1, f1, f2) or is_fixed(c0, c1, f1, f2):
            continue  # The kick would remove the fixed edge: spent, not applied.
        saved_tour[:] = tour
        saved_pos[:] = pos
        # New order of positions p0+1 .. p0+j: block C (old p0+i+1 .. p0+j), then block B.
        w = p0
        for t in range(i + 1, j + 1):
            v = saved_tour[(p0 + t) % m]
            w += 1
            if w == m:
                w = 0
            tour[w] = v
            pos[v] = w
        for t in range(1, i + 1):
            v = saved_tour[(p0 + t) % m]
            w += 1
            if w == m:
                w = 0
            tour[w] = v
            pos[v] = w
        kicked = (
            cur + d[a0 * m + b1] + d[c0 * m + a1] + d[b0 * m + c1]
            - d[a0 * m + a1] - d[b0 * m + b1] - d[c0 * m + c1]
        )  # fmt: skip
        push(queue, active, state, a0)
        push(queue, active, state, a1)
        push(queue, active, state, b0)
        push(queue, active, state, b1)
        push(queue, active, state, c0)
        push(queue, active, state, c1)
        new = kicked + descend(
            d,
            m,
            tour,
            pos,
            neigh,
            dn,
            k_near,
            f1,
            f2,
            dummy,
            eps,
            max_segment,
            queue,
            active,
            state,
        )
        if new <= cur + eps:
            cur = new
            kept += 1
        else:
            tour[:] = saved_tour
            pos[:] = saved_pos
    return kept
