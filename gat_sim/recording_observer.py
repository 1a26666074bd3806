"""A :class:`~gat_sim.recording.RolloutRecorder` driven by an executor: what to log after each
control step, and when.

:func:`attach_recorder` registers an observer on the executor (``Executor.observers``) that
logs the recorder's streams at their own rates on simulated time (its docstring says which).
The recorder knows how to draw; this module knows when an executor's run has something to
draw.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import rerun as rr

from gat_sim.errors import InvalidArgumentError
from gat_sim.recording import RolloutRecorder
from gat_sim.recording_layout import DRIVEN_PATH, TRACKS, default_blueprint, entity, person_color
from gat_sim.tasks import Op
from gat_sim.tracks import BASE_BODY

if TYPE_CHECKING:
    from gat_sim.executor import Executor
    from gat_sim.sensors import Cameras

__all__ = ["attach_recorder"]


def attach_recorder(
    recorder: RolloutRecorder,
    executor: Executor,
    *,
    cameras: Cameras | None = None,
    requested: Iterable[str] | None = None,
    dose_period_s: float = 1.0,
    blueprint: bool = True,
) -> None:
    """Record an executor's rollout with ``recorder`` as it runs (registers an observer on it).

    Logs the state now, then after every control step, each at its own rate on simulated
    time: the bodies' poses, the driven path and the people's tracks (the recorder's ``state_period_s``),
    the lamp, its beam, the FSM state and the current subtask (when they change), the dose
    fraction of every tracked surface (``dose_period_s``, only when it changed) and one frame
    of every camera of ``cameras`` at the first step of each subtask (at most one per
    the recorder's ``image_period_s``). ``requested``: the requested surface
    ids (the others are drawn grey; None: all). ``blueprint``: send
    :func:`default_blueprint` (framing the scene's training room).
    """
    if dose_period_s <= 0:
        raise InvalidArgumentError(f"dose_period_s must be > 0 s, got {dose_period_s}")
    people = [b.id for b in executor.scene.bystanders]
    if blueprint:
        recorder.send_blueprint(
            default_blueprint(
                room=executor.scene.room.training_room,
                people=people,
                cameras=list(cameras.configs) if cameras is not None else (),
            )
        )
    recorder.track(BASE_BODY, DRIVEN_PATH)
    for p in people:
        recorder.track(p, f"{TRACKS}/{entity(p)}")
    for k, p in enumerate(people):
        recorder.rec.log(
            f"{TRACKS}/{entity(p)}",
            rr.LineStrips3D.from_fields(radii=0.02, colors=[person_color(k)]),
            static=True,
        )
    recorder.rec.log(
        DRIVEN_PATH,
        rr.LineStrips3D.from_fields(radii=0.025, colors=[(255, 140, 0, 255)]),
        static=True,
    )
    recorder.log_beam_frame()
    # Steps, every point drawn: the lamp and the count change at instants.
    for path, name in (("robot/lamp_on", "lamp on"), ("dose/disinfected_requested", None)):
        recorder.rec.log(
            path,
            rr.SeriesLines(
                names=name or "requested surfaces at Φ_target",
                interpolation_mode=rr.components.InterpolationMode.StepAfter,
                aggregation_policy=rr.components.AggregationPolicy.Off,
            ),
            static=True,
        )
    lamp = executor.config.sweep.lamp
    beam_len_m = max(executor.config.sweep.standoffs_m)
    beam_half = lamp.beam.half_intensity_angle_rad
    surfaces = {s.id: s for s in executor.scene.surfaces()}
    tracked = [surfaces[sid] for sid in executor.patches.surface_ids if sid in surfaces]
    recorder.set_surfaces(tracked, requested=requested, data=executor.data)
    index = {s.id: k for k, s in enumerate(tracked)}
    status: list[tuple[bool, str, str | None]] = []
    last_dose = [-np.inf]
    last_fractions: list[np.ndarray] = []
    # The subtask last seen and its description (described once, not at every step).
    seen: list[Any] = [object(), None]

    def observe(ex: Executor, *, first: bool = False) -> None:
        data = ex.data
        t = float(data.time)
        recorder.log_state(data, force=first)
        current = ex.fsm.current
        begins = current is not seen[0]
        if begins:
            seen[:] = [current, None if current is None else _describe(current)]
        now = (ex.lamp_on, ex.fsm.state.value, seen[1])
        if not status or status[0] != now:
            was = status[0][0] if status else None
            status[:] = [now]
            recorder.log_robot_status(t, lamp_on=now[0], fsm_state=now[1], subtask=now[2])
            if was is None or was != now[0]:
                recorder.log_lamp_beam(t, now[0], length_m=beam_len_m, half_angle_rad=beam_half)
        if first or t - last_dose[0] >= dose_period_s:
            last_dose[0] = t
            by_id = ex.dose.surface_dose_fraction()
            fractions = np.array([by_id[s.id] for s in tracked])
            if not last_fractions or not np.array_equal(fractions, last_fractions[0]):
                last_fractions[:] = [fractions]
                recorder.log_dose(t, fractions)
                if current is not None and current.op is Op.DISINFECT and current.target in index:
                    value = float(fractions[index[current.target]])
                    recorder.rec.log("dose/current_surface", rr.Scalars(value))
        if cameras is not None and (begins or first):
            for name in cameras.configs:
                if recorder.image_due(t, name):  # render only a frame that is logged
                    recorder.log_image(t, name, cameras.rgb(data, name))

    mujoco.mj_kinematics(executor.model, executor.data)
    observe(executor, first=True)
    executor.observers.append(observe)


def _describe(subtask: Any) -> str:
    parts = [subtask.op.value]
    if subtask.target is not None:
        parts.append(subtask.target)
    return " ".join(parts)
