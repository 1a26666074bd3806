"""People tracked from the LiDAR: points off the static map, clustered, filtered, predicted.

:class:`PeopleTracker` never reads the people's true positions. Per scan it

1. keeps the returns between :attr:`TrackerConfig.min_z_m` and :attr:`~TrackerConfig.max_z_m`
   (not the floor, not the ceiling) that lie off the static map: farther than
   :attr:`~TrackerConfig.static_margin_m` from every obstacle of the believed map (its clearance
   field, :meth:`gat_sim.navigation.OccupancyGrid.clearance_at`);
2. clusters them (single linkage within :attr:`~TrackerConfig.cluster_gap_m`) and keeps
   clusters of a person's size (at most :attr:`~TrackerConfig.max_extent_m` across, at least
   :attr:`~TrackerConfig.min_points` returns); a cluster's position is its centroid;
3. associates clusters to tracks (nearest predicted position within
   :attr:`~TrackerConfig.gate_m`) and updates each track with an alpha-beta filter (position
   and velocity; Kalata 1984, "The tracking index", IEEE Trans. AES 20(2)). A cluster no live
   track takes may continue a lost track (unseen for more than one scan) whose history passes
   within the gate: the person is back on their loop after walking out of view (behind an
   object, through the door). A track unseen for :attr:`~TrackerConfig.drop_after_s` is
   dropped.

:meth:`PeopleTracker.predict` extrapolates each track: at constant velocity, and, once a track
has come back to where it was at least :attr:`~TrackerConfig.min_period_s` earlier (people in
the venue walk loops), by replaying its own history one period on (a periodic predictor). The
closed loop (``experiments.closed_loop``) defers a DISINFECT whose dwell would overlap a
predicted approach inside the safety radius; the interlock stays the last line of defence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gat_sim.components import planar_components
from gat_sim.errors import InvalidArgumentError
from gat_sim.navigation import OccupancyGrid

__all__ = ["PeopleTracker", "Track", "TrackerConfig"]


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`PeopleTracker` (module docstring).

    Attributes:
        min_z_m: Lowest return kept [m] (above the floor).
        max_z_m: Highest return kept [m] (an adult's stature, 1.68 m, plus margin).
        static_margin_m: Returns this close to a mapped obstacle are the map [m] (the LiDAR's
            range noise is 0.03 m; a wall's return lies on its surface).
        cluster_gap_m: Largest gap between returns of one cluster [m].
        max_extent_m: Largest cluster that can be one person [m] (a person's body is a 0.36 m
            wide capsule; seen from one side its returns span less).
        min_points: Fewest returns of a person's cluster.
        gate_m: Largest distance from a track's prediction to its next cluster [m] (1.2 m/s at
            2 Hz is 0.6 m per scan; twice that).
        alpha: Position gain of the alpha-beta filter [-].
        beta: Velocity gain of the alpha-beta filter [-].
        drop_after_s: A track unseen this long is dropped [s] (long enough to pick a person up
            again on their next lap).
        cv_horizon_s: How far ahead constant velocity is trusted [s] (people turn at walls and
            waypoints within a few metres).
        history_s: How much of each track's history is kept [s].
        min_period_s: Shortest loop period the periodic predictor accepts [s].
        period_match_m: A track is back where it was when within this distance [m].
        min_travel_m: A track whose positions never spread over more than this [m] is a static
            obstacle the map lacks (an object added or moved), not a walking person: it is not
            predicted (a person standing still is the interlock's to handle).
    """

    min_z_m: float = 0.15
    max_z_m: float = 1.9
    static_margin_m: float = 0.15
    cluster_gap_m: float = 0.3
    max_extent_m: float = 0.9
    min_points: int = 3
    gate_m: float = 1.2
    alpha: float = 0.6
    beta: float = 0.3
    drop_after_s: float = 90.0
    cv_horizon_s: float = 8.0
    history_s: float = 240.0
    min_period_s: float = 15.0
    period_match_m: float = 0.4
    min_travel_m: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "static_margin_m",
            "cluster_gap_m",
            "max_extent_m",
            "gate_m",
            "drop_after_s",
            "cv_horizon_s",
            "history_s",
            "min_period_s",
            "period_match_m",
            "min_travel_m",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidArgumentError(f"{name} must be finite and > 0, got {v!r}")
        if not 0 < self.alpha <= 1 or not 0 <= self.beta <= 1:
            raise InvalidArgumentError(
                f"alpha must be in (0, 1] and beta in [0, 1], got {self.alpha}, {self.beta}"
            )
        if self.min_points < 1 or not self.max_z_m > self.min_z_m:
            raise InvalidArgumentError(
                f"min_points must be >= 1 and max_z_m > min_z_m, got {self.min_points}, "
                f"{self.min_z_m}, {self.max_z_m}"
            )


@dataclass
class Track:
    """One tracked person.

    Attributes:
        id: Track number (in order of creation).
        xy: Filtered position [m].
        v_xy: Filtered velocity [m/s].
        t_s: Time of the last update [s].
        seen_s: Time it was last seen [s].
        history: ``(t [s], x [m], y [m])`` of its filtered positions, oldest first.
    """

    id: int
    xy: np.ndarray
    v_xy: np.ndarray
    t_s: float
    seen_s: float
    history: list[tuple[float, float, float]] = field(default_factory=list)
    _array: tuple[Any, np.ndarray] | None = field(
        default=None, init=False, repr=False, compare=False
    )
    _walked: tuple[Any, bool] | None = field(default=None, init=False, repr=False, compare=False)

    def history_array(self) -> np.ndarray:
        """:attr:`history` as an (n, 3) array, made again only when the history has changed.

        The history only grows at its end and loses its oldest entries, in time order, so its
        length with its first and last entries identify it, and the array made before holds
        all of it but the entries appended since: those alone are converted (a track's history
        is up to ``history_s`` of scans, and converting all of it on every scan was most of
        the tracker's update)."""
        h = self.history
        key = self._history_key()
        cached = self._array
        if cached is not None and cached[0] == key:
            return cached[1]
        array = None
        if cached is not None and h and len(cached[1]):
            old = cached[1]
            # Rows of the old array still in the history: from the first entry kept on.
            lo = int(np.searchsorted(old[:, 0], h[0][0]))
            kept = len(old) - lo
            if (
                lo < len(old)
                and kept <= len(h)
                and tuple(old[lo]) == h[0]
                and tuple(old[-1]) == h[kept - 1]
            ):
                new = np.asarray(h[kept:], dtype=float).reshape(-1, 3)
                array = np.concatenate([old[lo:], new])
        if array is None:
            array = np.asarray(h, dtype=float).reshape(-1, 3)
        self._array = (key, array)
        return array

    def _history_key(
        self,
    ) -> tuple[int, tuple[float, float, float], tuple[float, float, float]] | None:
        """What identifies the history (:meth:`history_array`): its length and its first and
        last entries (it grows at its end and loses its oldest entries); None when empty."""
        h = self.history
        return (len(h), h[0], h[-1]) if h else None

    def predicted_xy(self, t_s: float) -> np.ndarray:
        """Constant-velocity position at ``t_s`` [s]."""
        return self.xy + self.v_xy * (t_s - self.t_s)

    def walking(self, config: TrackerConfig) -> bool:
        """Whether its positions ever spread over more than ``min_travel_m`` (a person walking,
        not an unmapped static obstacle)."""
        h = self.history
        if len(h) < 2:
            return False
        # Asked of every track at every refresh of a dwell's hold: kept until the history or
        # the threshold changes.
        key = (self._history_key(), config.min_travel_m)
        if self._walked is None or self._walked[0] != key:
            h_xy = self.history_array()
            # Each column's extent on its own: a reduction over the rows of an (n, 3) array
            # (np.ptp(axis=0)) takes ten times as long for the same values.
            x, y = h_xy[:, 1], h_xy[:, 2]
            spread = max(x.max() - x.min(), y.max() - y.min())
            self._walked = (key, bool(spread > config.min_travel_m))
        return self._walked[1]

    def period_s(self, config: TrackerConfig) -> float | None:
        """The loop period [s]: the latest earlier time (at least ``min_period_s`` ago) the track
        was within ``period_match_m`` of where it is now, having gone more than
        ``min_travel_m`` away in between; None when it has not come back yet."""
        if len(self.history) < 3:
            return None
        h = self.history_array()
        now = h[-1]
        d = np.hypot(h[:, 1] - now[1], h[:, 2] - now[2])
        old = np.flatnonzero(
            (h[:, 0] <= now[0] - config.min_period_s) & (d < config.period_match_m)
        )
        for i in old[::-1]:
            if np.max(d[i:]) > config.min_travel_m:
                return float(now[0] - h[i, 0])
        return None

    def looped_xy(self, ts: np.ndarray, config: TrackerConfig) -> np.ndarray | None:
        """Its history replayed one (or more) loop periods on, at times ``ts`` [s]: (len(ts), 2)
        [m]; None when it has no period yet (:meth:`period_s`)."""
        period = self.period_s(config)
        if period is None:
            return None
        h = self.history_array()
        back = ts - period * np.ceil((ts - self.t_s) / period)  # into the observed past
        return np.stack(
            [np.interp(back, h[:, 0], h[:, 1]), np.interp(back, h[:, 0], h[:, 2])], axis=1
        )


class PeopleTracker:
    """Tracks people in LiDAR returns (module docstring).

    Args:
        static_map: The believed map's occupancy grid (room plus known objects).
        config: Settings.
    """

    def __init__(self, static_map: OccupancyGrid, config: TrackerConfig | None = None) -> None:
        self.static_map = static_map
        self.config = config or TrackerConfig()
        self.tracks: list[Track] = []
        self._next_id = 0

    def people_points(self, points_world: np.ndarray) -> np.ndarray:
        """The (n, 2) horizontal positions of the returns off the static map, at person height."""
        cfg = self.config
        p = np.asarray(points_world, dtype=float).reshape(-1, 3)
        # Row numbers and take, not boolean indexes of (n, 3) arrays (several times faster), and
        # whole rows taken before their x and y are cut out (a take of the rows of the (n, 2)
        # view of x and y takes four times as long).
        rows = np.flatnonzero((p[:, 2] >= cfg.min_z_m) & (p[:, 2] <= cfg.max_z_m))
        if not len(rows):
            return np.zeros((0, 2))
        off = self.static_map.clearance_at(p.take(rows, axis=0)[:, :2]) > cfg.static_margin_m
        return np.ascontiguousarray(p.take(rows.take(np.flatnonzero(off)), axis=0)[:, :2])

    def clusters(self, xy: np.ndarray) -> list[np.ndarray]:
        """Person-sized clusters of points (single linkage within ``cluster_gap_m``): centroids,
        the clusters numbered by their first point."""
        cfg = self.config
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        n = len(xy)
        if n == 0:
            return []
        label, _ = planar_components(xy, cfg.cluster_gap_m)
        # The points of each cluster in their order, from one stable sort, and every cluster's
        # extent from reductions at the runs' starts (not a slice and a ptp per cluster); the
        # mean of a kept cluster is its rows' mean (a sum by reduceat adds them in another
        # order, a few 1e-16 m off).
        grouped = xy.take(np.argsort(label, kind="stable"), axis=0)
        counts = np.bincount(label)
        starts = np.cumsum(counts) - counts
        extent = np.max(
            np.maximum.reduceat(grouped, starts) - np.minimum.reduceat(grouped, starts), axis=1
        )
        keep = np.flatnonzero((counts >= cfg.min_points) & (extent <= cfg.max_extent_m))
        return [grouped[starts[c] : starts[c] + counts[c]].mean(axis=0) for c in keep.tolist()]

    def update(self, points_world: np.ndarray, t_s: float) -> list[Track]:
        """One scan's returns (world frame, (N, 3) [m]) at time ``t_s`` [s]; the live tracks."""
        cfg = self.config
        centroids = self.clusters(self.people_points(points_world))
        free = list(range(len(centroids)))
        # Greedy nearest-neighbour association, closest pairs within the gate first.
        pairs: list[tuple[float, int, int]] = []
        if self.tracks and centroids:
            pred = np.array([tr.predicted_xy(t_s) for tr in self.tracks])
            c = np.asarray(centroids)
            dist = np.hypot(c[None, :, 0] - pred[:, None, 0], c[None, :, 1] - pred[:, None, 1])
            tis, cis = np.nonzero(dist <= cfg.gate_m)
            pairs = sorted(zip(dist[tis, cis].tolist(), tis.tolist(), cis.tolist(), strict=True))
        used_t: set[int] = set()
        for _, ti, ci in pairs:
            if ti in used_t or ci not in free:
                continue
            used_t.add(ti)
            free.remove(ci)
            self._correct(self.tracks[ti], centroids[ci], t_s)
        for ci in list(free):
            lost = [
                (float(np.min(np.hypot(*(tr.history_array()[:, 1:] - centroids[ci]).T))), ti)
                for ti, tr in enumerate(self.tracks)
                if ti not in used_t and t_s - tr.seen_s > 1.0 and tr.history
            ]
            if lost and min(lost)[0] <= cfg.gate_m:
                ti = min(lost)[1]
                used_t.add(ti)
                free.remove(ci)
                tr = self.tracks[ti]
                tr.xy, tr.v_xy, tr.t_s = np.asarray(centroids[ci], dtype=float), np.zeros(2), t_s
                self._correct(tr, centroids[ci], t_s)
        for ci in free:
            c = np.asarray(centroids[ci], dtype=float)
            self.tracks.append(
                Track(
                    self._next_id,
                    c.copy(),
                    np.zeros(2),
                    t_s,
                    t_s,
                    [(t_s, float(c[0]), float(c[1]))],
                )
            )
            self._next_id += 1
        self.tracks = [tr for tr in self.tracks if t_s - tr.seen_s <= cfg.drop_after_s]
        return list(self.tracks)

    def _correct(self, tr: Track, z: np.ndarray, t_s: float) -> None:
        cfg = self.config
        dt = t_s - tr.t_s
        pred = tr.predicted_xy(t_s)
        r = np.asarray(z, dtype=float) - pred
        tr.xy = pred + cfg.alpha * r
        if dt > 0:
            tr.v_xy = tr.v_xy + (cfg.beta / dt) * r
        tr.t_s = tr.seen_s = t_s
        tr.history.append((t_s, float(tr.xy[0]), float(tr.xy[1])))
        while tr.history and tr.history[0][0] < t_s - cfg.history_s:
            tr.history.pop(0)

    def predict(self, t0_s: float, t1_s: float, dt_s: float = 0.5) -> list[np.ndarray]:
        """Per walking track, its predicted positions (m, 2) [m] over ``[t0_s, t1_s]`` every
        ``dt_s``.

        Constant velocity from the last update (up to ``cv_horizon_s`` ahead), and, for a track
        with a loop period, its own history replayed one (or more) periods on; both are
        returned (an approach either predicts counts).
        """
        if not (dt_s > 0 and t1_s >= t0_s):
            raise InvalidArgumentError(
                f"need dt_s > 0 and t1_s >= t0_s, got {dt_s}, {t0_s}, {t1_s}"
            )
        ts = np.arange(t0_s, t1_s + 1e-9, dt_s)
        out = []
        for tr in self.tracks:
            if not tr.walking(self.config):
                continue
            ahead = ts - tr.t_s
            cv = (tr.xy + np.outer(ahead, tr.v_xy))[ahead <= self.config.cv_horizon_s]
            if t0_s - tr.seen_s > self.config.cv_horizon_s:
                cv = cv[:0]  # out of sight too long for its velocity to mean anything
            looped = tr.looped_xy(ts, self.config)
            out.append(cv if looped is None else np.concatenate([cv, looped]))
        return out

    def approach_within(self, xy: np.ndarray, radius_m: float, t0_s: float, t1_s: float) -> bool:
        """Whether a tracked person is predicted within ``radius_m`` [m] of ``xy`` in
        ``[t0_s, t1_s]`` [s]."""
        p = np.asarray(xy, dtype=float)[:2]
        return any(
            len(pred) and float(np.min(np.hypot(*(pred - p).T))) < radius_m
            for pred in self.predict(t0_s, t1_s)
        )
