"""People-aware scheduling for the closed loop: wait, defer or hold a dwell for a tracked person.

The closed loop (:mod:`experiments.closed_loop`) sees people only through a
:class:`gat_sim.people_tracking.PeopleTracker` fed by the robot's LiDAR, never their true paths.
Around every DISINFECT it acts at three moments, before the interlock has to:

1. **Deferral**, before driving to a target: the target's lamp reach (:func:`lamp_reach_xy`: where
   the lamp will be over the object's surfaces) is checked against the people's predicted paths
   over the *whole* dwell of the target's surfaces (:func:`clear_start_s`). When no start within
   the policy's ``people_wait_s`` is clear, but a start after the next target's work is, and the
   next target is clear now, the two swap: the robot does the next target first and comes back
   (:func:`defer_block`; each target at most once, so the order cannot churn).
2. **Waiting**, before a DISINFECT starts: hold still (lamp off) until its dwell is predicted
   clear, when such a start lies within ``people_wait_s``.
3. **Holding**, during a dwell: every control step of a lamp task the executor's control level
   asks :class:`DwellHold` whether a tracked person is predicted within the safety radius plus
   :data:`PEOPLE_MARGIN_M` of the lamp in the next :data:`HOLD_LOOKAHEAD_S`; if so the sweep
   pauses with the lamp shuttered (the trajectory time stops, the dwell resumes where it stopped)
   until the prediction is clear (:attr:`gat_sim.control.TrajectoryFollower.hold`).

The interlock (:mod:`gat_sim.safety`) stays the last line of defence: it still switches the lamp
off for anyone within the radius, whatever the prediction said, and those stops are counted as
``safety_stops``; a person the tracker does not predict (standing still, unseen) is its to handle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gat_sim.people_tracking import PeopleTracker
from gat_sim.surfaces import SemanticSurface
from gat_sim.tasks import Op, Subtask

__all__ = [
    "HOLD_LOOKAHEAD_S",
    "PEOPLE_MARGIN_M",
    "Block",
    "DwellHold",
    "block_at",
    "clear_start_s",
    "defer_block",
    "lamp_reach_xy",
]

#: Margin on the safety radius for the agent's predictions [m]: the tracker's centroid of a
#: person's returns lies up to a body radius (0.18 m, :data:`gat_sim.bystanders.PERSON_RADIUS_M`)
#: from their axis, and its filter lags a walker by a few centimetres.
PEOPLE_MARGIN_M = 0.3
#: How far ahead the hold during a dwell looks [s]: the tracker scans every 0.25 s
#: (``experiments.lidar_tracking.TRACK_PERIOD_S``) and the fastest person (1.2 m/s,
#: :mod:`gat_sim.bystanders`) walks 2.4 m in 2 s, so the hold starts well before a tracked
#: walker can reach the radius between two scans.
HOLD_LOOKAHEAD_S = 2.0
#: How often the hold re-predicts [s] (between, it reuses the last prediction's points).
HOLD_REFRESH_S = 0.25
#: Slowest track the hold extrapolates [m/s]: the slowest simulated walker goes 0.5 m/s
#: (:mod:`gat_sim.bystanders`); a cluster that barely moves is an object the map lacks, or a
#: person standing still, which the interlock handles (a hold on it would never end).
HOLD_MIN_SPEED_M_S = 0.2
#: A track unseen for longer than this is not extrapolated by the hold [s].
HOLD_MAX_UNSEEN_S = 1.0
#: Fewest updates of a track before the hold trusts its velocity (the alpha-beta filter starts
#: at rest and needs a few scans to pick up a walker's speed).
HOLD_MIN_UPDATES = 3
# The hold skips the distances while the lamp stays this much inside what its last distances
# left clear [m] (a nanometre: far above the rounding of distances of metres).
_CLEAR_MARGIN_M = 1e-9


def lamp_reach_xy(surfaces: Sequence[SemanticSurface], standoff_m: float) -> np.ndarray:
    """Where the lamp will be while it sweeps ``surfaces`` ((k, 2) [m]): each surface's centre,
    corners and edge midpoints, moved ``standoff_m`` [m] out along the normal's horizontal part
    (the lamp faces the surface at its stand-off), in the horizontal plane the interlock measures.
    """
    pts: list[np.ndarray] = []
    for s in surfaces:
        v = np.cross(s.normal, s.u_axis)
        out = s.center + standoff_m * s.normal
        for a in (-1.0, 0.0, 1.0):
            for b in (-1.0, 0.0, 1.0):
                pts.append(out + a * s.half_u * s.u_axis + b * s.half_v * v)
    return np.asarray(pts, dtype=float).reshape(-1, 3)[:, :2]


def clear_start_s(
    tracker: PeopleTracker,
    where: np.ndarray,
    radius_m: float,
    now_s: float,
    dwell_s: float,
    max_wait_s: float,
    step_s: float = 1.0,
) -> float | None:
    """The earliest start [s] within ``max_wait_s`` of ``now_s`` at which no tracked person is
    predicted within ``radius_m`` of any point of ``where`` ((k, 2) [m]) for ``dwell_s``; None
    when there is none (waiting would not help)."""
    pts = np.asarray(where, dtype=float).reshape(-1, 2)
    t1 = now_s + max_wait_s + dwell_s
    preds = [p for p in tracker.predict(now_s, t1, dt_s=0.5) if len(p)]
    if not preds:
        return float(now_s)
    # Per prediction, the times (the predictor's grid) at which it is inside the radius.
    ts = np.arange(now_s, t1 + 1e-9, 0.5)
    bad = np.zeros(len(ts), dtype=bool)
    for pred in preds:
        d = np.min(
            np.hypot(pred[:, None, 0] - pts[None, :, 0], pred[:, None, 1] - pts[None, :, 1]), 1
        )
        near = d < radius_m
        # predict() returns the constant-velocity part first (as many rows as its horizon
        # allows) and then, for a looping track, one row per time: map rows back to times.
        n = len(ts)
        if len(pred) >= n:
            bad |= near[-n:]
            cv = near[: len(pred) - n]
        else:
            cv = near
        bad[: len(cv)] |= cv
    for t in np.arange(now_s, now_s + max_wait_s + 1e-9, step_s):
        window = (ts >= t - 1e-9) & (ts <= t + dwell_s + 1e-9)
        if not bad[window].any():
            return float(t)
    return None


class DwellHold:
    """The agent's hold during a dwell (:attr:`gat_sim.control.TrajectoryFollower.hold`): True
    while a tracked person is predicted within ``radius_m`` [m] of the lamp in the next
    ``lookahead_s`` [s] (module docstring). Over so short a horizon it extrapolates at constant
    velocity every track seen in the last :data:`HOLD_MAX_UNSEEN_S`, updated at least
    :data:`HOLD_MIN_UPDATES` times, that moves at least :data:`HOLD_MIN_SPEED_M_S` (a person
    who comes out from behind an object counts from their third scan, before their track has
    walked the metre the periodic predictor asks for). A slower track that has walked
    (:meth:`gat_sim.people_tracking.Track.walking`: a person who stopped, turns, or whose filter
    has not yet picked up their new heading) holds at its position: the hold used to release
    on such a person inside the radius, and the lamp came on into the interlock (seed 0's
    demo: 9 stops, 6 of them so). A track that never walked is an object the map lacks and
    holds nothing. Replaying loops over so short a horizon held the demo's dwells for minutes
    (seed 0: 38 min instead of 30) for little gain."""

    def __init__(
        self,
        tracker: PeopleTracker,
        radius_m: float,
        lookahead_s: float = HOLD_LOOKAHEAD_S,
    ) -> None:
        self.tracker = tracker
        self.radius_m = radius_m
        self.lookahead_s = lookahead_s
        self._at_s = -math.inf
        self._points = np.zeros((0, 2))
        # (x, y, slack) [m]: where the lamp was when the points were last measured, and how far
        # beyond the radius the nearest lay (less the margin); None: measure.
        self._clear: tuple[float, float, float] | None = None
        #: Control steps on which it held.
        self.held_steps = 0

    def __call__(self, t_s: float, lamp_xy: np.ndarray) -> bool:
        if t_s - self._at_s >= HOLD_REFRESH_S or t_s < self._at_s:
            ahead = np.arange(0.0, self.lookahead_s + 1e-9, HOLD_REFRESH_S)
            pts = []
            for tr in self.tracker.tracks:
                if t_s - tr.seen_s > HOLD_MAX_UNSEEN_S or len(tr.history) < HOLD_MIN_UPDATES:
                    continue
                if float(np.hypot(*tr.v_xy)) >= HOLD_MIN_SPEED_M_S:
                    pts.append(tr.xy + np.outer(ahead + (t_s - tr.t_s), tr.v_xy))
                elif tr.walking(self.tracker.config):
                    pts.append(tr.xy[None, :])  # a walker who stopped or turns: where they are
            self._points = np.concatenate(pts) if pts else np.zeros((0, 2))
            self._at_s = t_s
            self._clear = None
        if not len(self._points):
            return False
        x, y = float(lamp_xy[0]), float(lamp_xy[1])
        clear = self._clear
        # The lamp is still nearer where the points were last measured from than they were
        # beyond the radius: by the triangle inequality none is inside it (the margin covers
        # the rounding of both distances), the answer the distances would give.
        if clear is not None and math.hypot(x - clear[0], y - clear[1]) < clear[2]:
            return False
        d = np.hypot(self._points[:, 0] - x, self._points[:, 1] - y)
        nearest = float(d.min())  # the method: half the time of np.min here
        held = nearest < self.radius_m
        self._clear = (x, y, nearest - self.radius_m - _CLEAR_MARGIN_M) if not held else None
        self.held_steps += held
        return held


@dataclass(frozen=True)
class Block:
    """One target's work in a plan: its NAVIGATE through the UVC_OFF after its DISINFECTs.

    Attributes:
        object_id: The target.
        start: Index of its NAVIGATE in the queue.
        stop: One past its last subtask.
        surfaces: The surfaces its DISINFECTs name, in order.
        dwell_s: The planned time of its DISINFECTs [s].
        lead_s: The planned time before its first DISINFECT (the NAVIGATE, UVC_ON) [s].
    """

    object_id: str
    start: int
    stop: int
    surfaces: tuple[str, ...]
    dwell_s: float
    lead_s: float

    @property
    def span_s(self) -> float:
        return self.lead_s + self.dwell_s


def block_at(queue: Sequence[Subtask], times: Sequence[float], start: int) -> Block | None:
    """The block whose NAVIGATE is ``queue[start]`` (None when it is not a NAVIGATE to an object
    followed by DISINFECTs of that object's surfaces only)."""
    if start >= len(queue) or queue[start].op is not Op.NAVIGATE:
        return None
    oid = queue[start].object_id
    if oid is None:
        return None
    k, surfaces, dwell, lead = start + 1, [], 0.0, float(times[start])
    while k < len(queue) and queue[k].op is not Op.NAVIGATE:
        sub = queue[k]
        if sub.op is Op.DISINFECT:
            if sub.object_id != oid:
                return None
            surfaces.append(str(sub.target))
            dwell += float(times[k])
        elif not surfaces:
            lead += float(times[k])
        k += 1
    if not surfaces:
        return None
    return Block(oid, start, k, tuple(surfaces), dwell, lead)


def defer_block(
    queue: list[Subtask],
    times: list[float],
    tracker: PeopleTracker,
    reach_of: dict[str, np.ndarray],
    radius_m: float,
    now_s: float,
    max_wait_s: float,
) -> bool:
    """Swap the block at the head of ``queue`` with the next one when its whole dwell is predicted
    to meet a person now (no clear start within ``max_wait_s``), the next block is clear now, and
    the first is clear once the next is done (module docstring). ``reach_of``: each block's
    target's lamp reach (:func:`lamp_reach_xy`). Returns whether it swapped (``queue`` and
    ``times`` in place)."""
    first = block_at(queue, times, 0)
    if first is None or first.object_id not in reach_of:
        return False
    second = block_at(queue, times, first.stop)
    if second is None or second.object_id not in reach_of:
        return False
    arrive = now_s + first.lead_s
    here = reach_of[first.object_id]
    if clear_start_s(tracker, here, radius_m, arrive, first.dwell_s, max_wait_s) is not None:
        return False  # clear now, or after a short wait: no need to go elsewhere
    there = reach_of[second.object_id]
    if clear_start_s(tracker, there, radius_m, now_s + second.lead_s, second.dwell_s, 0.0) is None:
        return False
    back = now_s + second.span_s + first.lead_s
    if clear_start_s(tracker, here, radius_m, back, first.dwell_s, max_wait_s) is None:
        return False  # no better later: deferring would only cost the drive
    a, b = slice(first.start, first.stop), slice(second.start, second.stop)
    queue[:] = queue[b] + queue[a] + queue[second.stop :]
    times[:] = times[b] + times[a] + times[second.stop :]
    return True
