"""The offline neural generator of GAT, in numpy.

A sequence is built one subtask at a time. At each step *every* subtask of the problem is a
candidate, valid or not: STOP (end the sequence), UVC_ON, UVC_OFF, NAVIGATE to each target,
PERCEIVE each target outside the prior map, DISINFECT each requested surface. A small MLP scores
each candidate from its features (:data:`FEATURES`: its kind, the lamp state, whether the robot is
at the candidate's object, visited/perceived/done flags, the distance from the robot and its rank
among the unvisited targets, whether it is the next target of the current solution S_c the
generator is shown, and products of the kind with the lamp and position flags); the next subtask is
sampled from the softmax of the scores divided by a temperature. Nothing is masked, so the
generator can make the mistakes an untrained planner makes (a wrong order, a forgotten or extra
lamp step, a DISINFECT away from its object, a long jump across the room, stopping early or
looping) and the analytical model sees and repairs them.

Learning is imitation of the AM's sequences: teacher-forced replay of the target sequence,
cross-entropy of the target candidate at each step (mean per step), Adam. Pretraining
(:mod:`planners.generators.train`) fits the shipped weights ``planners/data/nn_generator.npz`` on
AM-repaired sequences of random problems; inside the GAT loop :meth:`NNGenerator.learn` fine-tunes
on the AM's output of the current problem (the paper's expert-knowledge transfer).

Dwell times are not learned: a DISINFECT carries the problem's dose-model dwell.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from gat_sim.errors import InvalidArgumentError, ModelError
from gat_sim.tasks import Op, Subtask, object_of
from planners.generators.base import Feedback
from planners.logic import object_order
from planners.problem import PlanningProblem

__all__ = [
    "FEATURES",
    "PRETRAINED_WEIGHTS",
    "TOUR_FEATURES",
    "NNConfig",
    "NNGenerator",
    "stack_replays",
]

log = logging.getLogger(__name__)

PRETRAINED_WEIGHTS = "nn_generator.npz"

_KINDS = ("stop", "uvc_on", "uvc_off", "navigate", "perceive", "disinfect")
FEATURES: tuple[str, ...] = (
    "bias",
    *(f"is_{k}" for k in _KINDS),
    "lamp_on",
    "at_target_with_remaining",
    "needs_perceive_here",
    "all_surfaces_done",
    "all_visited",
    "obj_visited",
    "obj_is_current",
    "obj_remaining_frac",
    "obj_unknown_unperceived",
    "surface_done",
    "log_distance",
    "is_nearest_unvisited",
    "rank_among_unvisited",
    "log_distance_over_nearest",
    "is_hint_next",
    "is_hint_next2",
    *(f"{k}_x_lamp_on" for k in _KINDS),
    *(f"{k}_x_at_target_with_remaining" for k in _KINDS),
    *(f"{k}_x_all_visited" for k in _KINDS),
)
#: Optional tour-construction features (:attr:`NNConfig.tour_features`), per object row: how
#: isolated the candidate is among the unvisited (log distance to its nearest other unvisited
#: target over the scale, and the unvisited targets within two scales of it, over 10), how far it
#: is from the start (log, alone and times the visited fraction: the tour must close there), and
#: whether going there moves away from the previous node (tanh of the distance gained from it over
#: the scale), plus the visited fraction. Without them the network can express little more than
#: nearest neighbour (``benchmarks/bench_nn_features.py``). The shipped pretrained weights do not
#: use them; :meth:`NNGenerator.with_tour_features` adds them at zero weight.
TOUR_FEATURES: tuple[str, ...] = (
    "log_nearest_other_unvisited",
    "unvisited_within_2_scales",
    "log_distance_to_start",
    "log_distance_to_start_x_visited_frac",
    "away_from_previous",
    "visited_frac",
)
_F = {name: i for i, name in enumerate(FEATURES)}
# Candidate rows: STOP, UVC_ON, UVC_OFF, then NAVIGATE per target from row _NAV0, PERCEIVE per
# object outside the prior, DISINFECT per surface. A row's kind code is its index in _KINDS.
_STOP, _ON, _OFF = 0, 1, 2
_NAV0 = 3
_KIND = {k: i for i, k in enumerate(_KINDS)}
_ADAM_B1, _ADAM_B2, _ADAM_EPS = 0.9, 0.999, 1e-8  # Kingma & Ba (2015) defaults


@dataclass(frozen=True)
class NNConfig:
    """Hyper-parameters of the neural generator.

    Attributes:
        hidden: Width of the hidden tanh layer. 32 keeps a 125-target proposal in milliseconds.
        temperature: Softmax temperature of sampling (1: the model's own probabilities; lower is
            greedier, higher more diverse).
        learning_rate: Adam step size of online fine-tuning.
        finetune_steps: Adam steps per :meth:`NNGenerator.learn` call (each on the whole target
            sequence).
        max_steps_per_item: A proposal stops after ``max_steps_per_item × (targets + surfaces) +
            10`` steps even without STOP (a looping untrained network must end).
        tour_features: Score with :data:`TOUR_FEATURES` too (after :data:`FEATURES`).
    """

    hidden: int = 32
    temperature: float = 1.0
    learning_rate: float = 0.01
    finetune_steps: int = 5
    max_steps_per_item: int = 4
    tour_features: bool = False

    @property
    def features(self) -> tuple[str, ...]:
        """The network's input features, in order."""
        return FEATURES + TOUR_FEATURES if self.tour_features else FEATURES

    def __post_init__(self) -> None:
        if not isinstance(self.hidden, int) or self.hidden < 1:
            raise InvalidArgumentError(f"hidden must be an int >= 1, got {self.hidden!r}")
        for name in ("temperature", "learning_rate"):
            if not (getattr(self, name) > 0):
                raise InvalidArgumentError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("finetune_steps", "max_steps_per_item"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 0:
                raise InvalidArgumentError(
                    f"{name} must be an int >= 0, got {getattr(self, name)!r}"
                )


class _Episode:
    """The symbolic state of one sequence being built, and the candidates' features."""

    def __init__(
        self, problem: PlanningProblem, hint: Sequence[str], tour_features: bool = False
    ) -> None:
        self.problem = problem
        self.tour_features = tour_features
        n = problem.n_targets
        self.n = n
        self.surfaces = [s for t in problem.targets for s in t.surfaces]
        self.m = m = len(self.surfaces)
        self.surf_obj = np.asarray(
            [problem.index_of(object_of(s.surface_id)) for s in self.surfaces], dtype=int
        )
        self.n_surf = np.asarray([len(t.surfaces) for t in problem.targets], dtype=float)
        self.known = np.asarray([t.known for t in problem.targets], dtype=bool)
        # PERCEIVE candidates exist for the objects outside the prior only: perceiving a known
        # object is neither required nor a rule violation, just time, and would double the
        # candidates of a patrol.
        self.perc_obj = np.flatnonzero(~self.known)
        self.perc_row = {int(i): _NAV0 + n + k for k, i in enumerate(self.perc_obj)}
        u = len(self.perc_obj)
        self.dis0 = dis0 = _NAV0 + n + u
        self.surf_row = {s.surface_id: dis0 + j for j, s in enumerate(self.surfaces)}
        self.C = C = dis0 + m
        kind = np.zeros(C, dtype=int)
        kind[_ON], kind[_OFF] = _KIND["uvc_on"], _KIND["uvc_off"]
        kind[_NAV0 : _NAV0 + n] = _KIND["navigate"]
        kind[_NAV0 + n : dis0] = _KIND["perceive"]
        kind[dis0:] = _KIND["disinfect"]
        self.kind = kind
        cand_obj = np.full(C, -1, dtype=int)
        cand_obj[_NAV0 : _NAV0 + n] = np.arange(n)
        cand_obj[_NAV0 + n : dis0] = self.perc_obj
        cand_obj[dis0:] = self.surf_obj
        self.cand_obj = cand_obj
        self.has_obj = cand_obj >= 0
        self.obj_rows = np.nonzero(self.has_obj)[0]
        self.obj_of_rows = cand_obj[self.obj_rows]
        self.dis_rows = np.arange(dis0, C)
        dist = problem.distance_m
        if n > 1:
            off = dist[1:, 1:] + np.diag(np.full(n, np.inf))
            scale = float(np.median(off.min(axis=1)))
        else:
            scale = float(dist[0, 1:].mean()) if n else 1.0
        self.scale = scale if scale > 1e-9 else 1.0
        self.dist = dist
        width = len(FEATURES) + (len(TOUR_FEATURES) if tour_features else 0)
        self.static = np.zeros((C, width))
        self.static[:, _F["bias"]] = 1.0
        self.static[np.arange(C), _F["is_stop"] + kind] = 1.0
        self.hint = [problem.index_of(o) for o in hint if problem.has_target(o)]
        self.hint_pos = np.full(n, -1, dtype=int)
        for p, i in enumerate(self.hint):
            self.hint_pos[i] = p
        # state
        self.cur = -1  # object index the robot is at; -1 at the start or nowhere
        self.node = 0
        self.prev_node = 0  # the node before the last move
        self.lamp = False
        self.visited = np.zeros(n, dtype=bool)
        self.perceived = np.zeros(n, dtype=bool)
        self.done = np.zeros(m, dtype=bool)
        self.remaining = self.n_surf.copy()

    def _hint_next(self) -> tuple[int, int]:
        if not self.hint:
            return -1, -1
        start = self.hint_pos[self.cur] + 1 if self.cur >= 0 and self.hint_pos[self.cur] >= 0 else 0
        found: list[int] = []
        L = len(self.hint)
        for k in range(L):
            i = self.hint[(start + k) % L]
            if not self.visited[i]:
                found.append(i)
                if len(found) == 2:
                    break
        found += [-1] * (2 - len(found))
        return found[0], found[1]

    def features(self) -> np.ndarray:
        n = self.n
        X = self.static.copy()
        cur = self.cur
        here_rem = cur >= 0 and self.remaining[cur] > 0
        needs_perc = here_rem and not self.known[cur] and not self.perceived[cur]
        all_done = bool(self.done.all()) if self.m else True
        all_visited = bool(self.visited.all()) if n else True
        g = np.asarray(
            [
                float(self.lamp),
                float(here_rem),
                float(needs_perc),
                float(all_done),
                float(all_visited),
            ],
            dtype=float,
        )
        X[:, _F["lamp_on"] : _F["lamp_on"] + 5] = g
        if n:
            d = self.dist[self.node, 1:]
            unv = ~self.visited
            rank = np.ones(n)
            near = np.zeros(n)
            rel = np.zeros(n)
            if unv.any():
                du = d[unv]
                order = np.argsort(du, kind="stable")
                r = np.empty(len(du))
                r[order] = np.arange(len(du))
                rank[unv] = r / max(1, len(du) - 1) if len(du) > 1 else 0.0
                dmin = du.min()
                near[unv] = (du <= dmin + 1e-12).astype(float)
                rel = np.log1p(np.maximum(d - dmin, 0.0) / self.scale)
            hn1, hn2 = self._hint_next()
            h1 = np.zeros(n)
            h2 = np.zeros(n)
            if hn1 >= 0:
                h1[hn1] = 1.0
            if hn2 >= 0:
                h2[hn2] = 1.0
            is_cur = np.zeros(n)
            if cur >= 0:
                is_cur[cur] = 1.0
            rem = np.divide(self.remaining, self.n_surf, out=np.zeros(n), where=self.n_surf > 0)
            per_obj = np.stack(
                [
                    self.visited.astype(float),
                    is_cur,
                    rem,
                    (~self.known & ~self.perceived).astype(float),
                    np.zeros(n),
                    np.log1p(d / self.scale),
                    near,
                    rank,
                    rel,
                    h1,
                    h2,
                ],
                axis=1,
            )
            X[self.obj_rows, _F["obj_visited"] : _F["obj_visited"] + per_obj.shape[1]] = per_obj[
                self.obj_of_rows
            ]
            if self.m:
                X[self.dis_rows, _F["surface_done"]] = self.done
        base = _F["stop_x_lamp_on"]
        k = len(_KINDS)
        onehot = X[:, _F["is_stop"] : _F["is_stop"] + k]
        X[:, base : base + k] = onehot * g[0]
        X[:, base + k : base + 2 * k] = onehot * g[1]
        X[:, base + 2 * k : base + 3 * k] = onehot * g[4]
        if self.tour_features and n:
            X[self.obj_rows, len(FEATURES) :] = self._tour_features()[self.obj_of_rows]
        return X

    def _tour_features(self) -> np.ndarray:
        """:data:`TOUR_FEATURES` per target, shape (n, 6)."""
        n, unv = self.n, ~self.visited
        between = self.dist[1:, 1:][:, unv]  # target -> unvisited target [m]
        others = np.flatnonzero(unv)
        between[others, np.arange(len(others))] = np.inf  # not itself
        nearest = between.min(axis=1) if len(others) else np.zeros(n)
        nearest = np.where(np.isfinite(nearest), nearest, 0.0)
        nearby = (between <= 2.0 * self.scale).sum(axis=1) / 10.0
        to_start = np.log1p(self.dist[1:, 0] / self.scale)
        visited_frac = float(self.visited.mean())
        away = np.zeros(n)
        if self.prev_node != self.node:
            gained = self.dist[self.prev_node, 1:] - self.dist[self.prev_node, self.node]
            away = np.tanh(gained / self.scale)
        return np.stack(
            [
                np.log1p(nearest / self.scale),
                nearby,
                to_start,
                to_start * visited_frac,
                away,
                np.full(n, visited_frac),
            ],
            axis=1,
        )

    def index_of(self, step: Subtask | None) -> int:
        """The candidate row of a subtask (None is STOP)."""
        if step is None:
            return _STOP
        p = self.problem
        if step.op is Op.UVC_ON:
            return _ON
        if step.op is Op.UVC_OFF:
            return _OFF
        if step.op is Op.NAVIGATE and step.target is not None and p.has_target(step.target):
            return _NAV0 + p.index_of(step.target)
        if step.op is Op.PERCEIVE and p.has_target(str(step.target)):
            row = self.perc_row.get(p.index_of(str(step.target)))
            if row is not None:
                return row
        if step.op is Op.DISINFECT and step.target in self.surf_row:
            return self.surf_row[str(step.target)]
        raise InvalidArgumentError(f"{step} is not a candidate of this problem")

    def apply(self, row: int) -> Subtask | None:
        n = self.n
        if row == _STOP:
            return None
        if row == _ON:
            self.lamp = True
            return Subtask(Op.UVC_ON)
        if row == _OFF:
            self.lamp = False
            return Subtask(Op.UVC_OFF)
        if row < _NAV0 + n:
            i = row - _NAV0
            if self.node != i + 1:
                self.prev_node = self.node
            self.cur, self.node = i, i + 1
            self.visited[i] = True
            return Subtask(Op.NAVIGATE, target=self.problem.targets[i].object_id)
        if row < self.dis0:
            i = int(self.perc_obj[row - _NAV0 - n])
            self.perceived[i] = True
            return Subtask(Op.PERCEIVE, target=self.problem.targets[i].object_id)
        j = row - self.dis0
        surf = self.surfaces[j]
        at_obj = self.cur == self.surf_obj[j]
        # The symbolic effect mirrors the logic level's: a surface counts as done only where it
        # could really be irradiated (at its object, lamp on).
        if not self.done[j] and at_obj and self.lamp:
            self.done[j] = True
            self.remaining[self.surf_obj[j]] -= 1
        return Subtask(Op.DISINFECT, target=surf.surface_id, dwell_s=surf.dwell_s)


def stack_replays(
    parts: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One mini-batch from several :meth:`NNGenerator.replay` results (rows stacked, segment
    starts and target rows offset)."""
    xs, starts, rows = [], [], []
    offset = 0
    for X, s, r in parts:
        xs.append(X)
        starts.append(s + offset)
        rows.append(r + offset)
        offset += X.shape[0]
    return np.concatenate(xs), np.concatenate(starts), np.concatenate(rows)


def _segment_softmax(s: np.ndarray, starts: np.ndarray, seg: np.ndarray) -> np.ndarray:
    smax = np.maximum.reduceat(s, starts)
    e = np.exp(s - smax[seg])
    return e / np.add.reduceat(e, starts)[seg]


class NNGenerator:
    """The neural generator (implements :class:`planners.generators.base.Generator`).

    Args:
        weights: ``{"W1": (F, H), "b1": (H,), "w2": (H,)}``; random (an untrained network) when
            None.
        config: Hyper-parameters.
        seed: Seed of the random initialization (when ``weights`` is None).
    """

    name = "nn"

    def __init__(
        self,
        weights: dict[str, np.ndarray] | None = None,
        config: NNConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.config = config or NNConfig()
        F, H = len(self.config.features), self.config.hidden
        if weights is None:
            rng = np.random.default_rng(seed)
            weights = {
                "W1": rng.normal(0.0, 1.0 / np.sqrt(F), (F, H)),
                "b1": np.zeros(H),
                "w2": rng.normal(0.0, 1.0 / np.sqrt(H), H),
            }
        shapes = {"W1": (F, H), "b1": (H,), "w2": (H,)}
        for key, shape in shapes.items():
            if key not in weights or np.shape(weights[key]) != shape:
                raise ModelError(
                    f"weights[{key!r}] must have shape {shape} for {F} features and hidden {H}, "
                    f"got {None if key not in weights else np.shape(weights[key])}"
                )
        self.params = {k: np.array(weights[k], dtype=np.float64) for k in shapes}
        self._adam_m = {k: np.zeros_like(v) for k, v in self.params.items()}
        self._adam_v = {k: np.zeros_like(v) for k, v in self.params.items()}
        self._adam_t = 0
        self._last_hint: tuple[int, tuple[str, ...]] | None = None

    # --- persistence --------------------------------------------------------------------------

    @classmethod
    def load(cls, path: str | Path, config: NNConfig | None = None) -> NNGenerator:
        """Load weights saved by :meth:`save`."""
        with np.load(path) as data:
            names = tuple(str(x) for x in data["features"])
            if names not in (FEATURES, FEATURES + TOUR_FEATURES):
                raise ModelError(
                    f"{path}: trained on features {names}, this code has {FEATURES} "
                    f"(and optionally {TOUR_FEATURES})"
                )
            hidden = int(data["W1"].shape[1])
            cfg = config or NNConfig(hidden=hidden, tour_features=names != FEATURES)
            if cfg.features != names:
                raise ModelError(
                    f"{path} has {'' if names != FEATURES else 'no '}tour features, the config "
                    f"asks for tour_features={cfg.tour_features}"
                )
            return cls({k: data[k] for k in ("W1", "b1", "w2")}, cfg)

    @classmethod
    def pretrained(cls, config: NNConfig | None = None) -> NNGenerator:
        """The shipped pretrained generator (``planners/data/nn_generator.npz``)."""
        ref = resources.files("planners") / "data" / PRETRAINED_WEIGHTS
        with resources.as_file(ref) as path:
            if not path.exists():
                raise ModelError(
                    f"{path} is missing; train it with `python -m planners.generators.train`"
                )
            return cls.load(path, config)

    def save(self, path: str | Path, **metadata: object) -> None:
        """Save the weights (and string metadata, e.g. the training command) to ``.npz``."""
        arrays: dict[str, np.ndarray] = {"features": np.asarray(self.config.features)}
        arrays.update({k: v.astype(np.float32) for k, v in self.params.items()})
        arrays.update({f"meta_{k}": np.asarray(str(v)) for k, v in metadata.items()})
        np.savez_compressed(path, **arrays)  # type: ignore[arg-type]

    def with_tour_features(self) -> NNGenerator:
        """This network with :data:`TOUR_FEATURES` added at zero weight (a copy): it scores every
        candidate as this one does until it is trained; the optimizer state starts afresh."""
        if self.config.tour_features:
            raise ModelError("the network already has the tour features")
        pad = np.zeros((len(TOUR_FEATURES), self.config.hidden))
        weights = dict(self.params, W1=np.vstack([self.params["W1"], pad]))
        return NNGenerator(weights, dataclasses.replace(self.config, tour_features=True))

    # --- the network --------------------------------------------------------------------------

    def scores(self, X: np.ndarray) -> np.ndarray:
        """Scores (logits) of candidate rows ``X`` (C, F)."""
        p = self.params
        return np.tanh(X @ p["W1"] + p["b1"]) @ p["w2"]

    # --- Generator protocol -------------------------------------------------------------------

    def propose(
        self, problem: PlanningProblem, feedback: Feedback, rng: np.random.Generator
    ) -> list[Subtask]:
        """Sample a sequence, shown the current solution S_c (``feedback.best_sequence``)."""
        hint = tuple(object_order(feedback.best_sequence, problem))
        self._last_hint = (id(problem), hint)
        ep = _Episode(problem, hint, self.config.tour_features)
        cap = self.config.max_steps_per_item * (ep.n + ep.m) + 10
        tau = self.config.temperature
        out: list[Subtask] = []
        for _ in range(cap):
            s = self.scores(ep.features()) / tau
            p = np.exp(s - s.max())
            cdf = np.cumsum(p)
            row = int(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"))
            step = ep.apply(min(row, ep.C - 1))
            if step is None:
                break
            out.append(step)
        return out

    def _replay(
        self, problem: PlanningProblem, target: Sequence[Subtask], hint: Sequence[str]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Teacher-forced features of a target sequence: rows (R, F), segment starts, targets."""
        ep = _Episode(problem, hint, self.config.tour_features)
        blocks, starts, rows = [], [], []
        offset = 0
        for step in [*target, None]:
            X = ep.features()
            row = ep.index_of(step)
            blocks.append(X)
            starts.append(offset)
            rows.append(offset + row)
            offset += X.shape[0]
            if step is not None:
                ep.apply(row)
        return np.concatenate(blocks), np.asarray(starts), np.asarray(rows)

    def loss_and_grads(
        self, X: np.ndarray, starts: np.ndarray, rows: np.ndarray
    ) -> tuple[float, dict[str, np.ndarray]]:
        """Mean cross-entropy per step of the target rows, and its gradient."""
        p = self.params
        seg = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, X.shape[0])))
        h = np.tanh(X @ p["W1"] + p["b1"])
        s = h @ p["w2"]
        prob = _segment_softmax(s, starts, seg)
        T = len(starts)
        loss = float(-np.log(np.maximum(prob[rows], 1e-300)).mean())
        ds = prob
        ds[rows] -= 1.0
        ds /= T
        dz = np.outer(ds, p["w2"]) * (1.0 - h * h)
        return loss, {"W1": X.T @ dz, "b1": dz.sum(axis=0), "w2": h.T @ ds}

    def adam_step(self, grads: dict[str, np.ndarray], learning_rate: float) -> None:
        """One Adam update."""
        self._adam_t += 1
        t = self._adam_t
        for k, g in grads.items():
            self._adam_m[k] = _ADAM_B1 * self._adam_m[k] + (1 - _ADAM_B1) * g
            self._adam_v[k] = _ADAM_B2 * self._adam_v[k] + (1 - _ADAM_B2) * g * g
            mhat = self._adam_m[k] / (1 - _ADAM_B1**t)
            vhat = self._adam_v[k] / (1 - _ADAM_B2**t)
            self.params[k] -= learning_rate * mhat / (np.sqrt(vhat) + _ADAM_EPS)

    def replay(
        self, problem: PlanningProblem, target: Sequence[Subtask], hint: Sequence[str] = ()
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Public teacher-forced replay (for training scripts): (rows, starts, target rows)."""
        return self._replay(problem, target, hint)

    def loss(
        self, problem: PlanningProblem, target: Sequence[Subtask], hint: Sequence[str] = ()
    ) -> float:
        """Imitation loss of ``target`` (mean cross-entropy per step), without learning."""
        return self.loss_and_grads(*self._replay(problem, target, hint))[0]

    def learn(self, problem: PlanningProblem, target: list[Subtask]) -> float | None:
        """Fine-tune on the AM's sequence; returns the loss before the update.

        The context replayed is the one of the last proposal on this problem (the S_c it was
        shown), so the network learns to map what it saw to what the AM made of it.
        """
        hint: tuple[str, ...] = ()
        if self._last_hint is not None and self._last_hint[0] == id(problem):
            hint = self._last_hint[1]
        batch = self._replay(problem, target, hint)
        loss, grads = self.loss_and_grads(*batch)
        for i in range(self.config.finetune_steps):
            if i:
                grads = self.loss_and_grads(*batch)[1]
            self.adam_step(grads, self.config.learning_rate)
        return loss
