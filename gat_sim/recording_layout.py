"""The default layout of a rollout recording (a Rerun blueprint) and the entity paths it names.

The layout: on the left the room from above (dose-coloured surfaces, planned and driven path,
people's tracks) and a view that follows the robot; on the right the camera and a status
document, the events and violations log, and tabs of plots on ``sim_time`` (lamp, dose, FSM
state) and GAT's curves (on ``gat_iteration``). The time panel opens on ``sim_time``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from gat_sim.tracks import BASE_BODY

if TYPE_CHECKING:
    import rerun.blueprint as rrb

    from gat_sim.footprints import Rect

__all__ = [
    "BODIES",
    "DRIVEN_PATH",
    "GAT_TIMELINE",
    "LIDAR",
    "PERCEIVED",
    "PERCEIVED_RGBA",
    "PERSON_TRAIL_S",
    "PLANNED_PATH",
    "PLANNED_SURFACE_RGBA",
    "SIM_TIMELINE",
    "SURFACES",
    "TRACKS",
    "UNREQUESTED_RGBA",
    "default_blueprint",
    "dose_colors",
    "entity",
    "person_color",
]

SIM_TIMELINE = "sim_time"
GAT_TIMELINE = "gat_iteration"
BODIES = "world/bodies"
PLANNED_PATH = "world/paths/planned"
DRIVEN_PATH = "world/paths/driven"
TRACKS = "world/tracks"
SURFACES = "world/surfaces"
LIDAR = "world/lidar"
#: What perception measured (``<object id>/planes``, ``<object id>/points``), perception scenarios.
PERCEIVED = "world/perceived"
#: Colour of the measured planes and fused clouds (viewer), RGBA 0-255: blue, apart from the
#: dose colours of the true surfaces they are measurements of.
PERCEIVED_RGBA = (40, 120, 255, 255)
#: Colour of the surfaces the planner planned on in the perception scenarios (each measured
#: plane levelled or made upright as its part, grown by the coverage margin), RGBA 0-255:
#: white, apart from the measured planes' blue, the paths' blue and orange and the dose colours.
PLANNED_SURFACE_RGBA = (255, 255, 255, 255)
#: How much of a person's track the default layout shows behind the time cursor [s].
PERSON_TRAIL_S = 60.0
#: Colour of the surfaces that were not requested (viewer and pictures), RGBA 0-255.
UNREQUESTED_RGBA = (150, 150, 150, 255)
#: Playback speed the time panel opens with (a 30 min episode plays in a minute).
PLAYBACK_SPEED = 30.0
_PERSON_COLORS = ((230, 80, 160), (40, 170, 170), (150, 110, 60), (120, 120, 220))
_ENTITY_CHARS = re.compile(r"[^A-Za-z0-9_\-.]")


def entity(name: str) -> str:
    """A MuJoCo name as one entity path part."""
    return _ENTITY_CHARS.sub("_", name)


def dose_colors(fraction: np.ndarray) -> np.ndarray:
    """RGBA uint8 colours from red (dose fraction 0) through yellow to green (1 and above)."""
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    red = np.where(f < 0.5, 1.0, 2.0 * (1.0 - f))
    green = np.where(f < 0.5, 2.0 * f, 1.0)
    rgba = np.stack([red, green, np.zeros_like(f), np.ones_like(f)], axis=-1)
    return (255 * rgba).astype(np.uint8)


def person_color(k: int) -> tuple[int, int, int]:
    """The colour of the k-th person's track (viewer and pictures), RGB 0-255."""
    return _PERSON_COLORS[k % len(_PERSON_COLORS)]


def default_blueprint(
    *,
    room: Rect,
    people: Sequence[str] = (),
    cameras: Sequence[str] = (),
    base_entity: str = f"{BODIES}/{BASE_BODY}",
) -> rrb.Blueprint:
    """The layout sent with a rollout recording.

    Args:
        room: The region the top-down view frames [m] (the training room).
        people: Person body names (their tracks get a trailing time range).
        cameras: Camera names logged under ``cameras/``.
        base_entity: Entity the follow view tracks.
    """
    # Here, not at the top: the names and colours above serve commands that never record
    # (the env's dose colours, the overview picture), and rerun takes about 1 s to import.
    import rerun as rr
    import rerun.blueprint as rrb

    cx, cy = room.center
    span = max(room.width, room.depth)
    trails: dict[Any, Any] = {
        DRIVEN_PATH: [
            rr.VisibleTimeRange(
                SIM_TIMELINE,
                start=rr.TimeRangeBoundary.infinite(),
                end=rr.TimeRangeBoundary.cursor_relative(),
            )
        ],
    }
    for p in people:
        trails[f"{TRACKS}/{entity(p)}"] = [
            rr.VisibleTimeRange(
                SIM_TIMELINE,
                start=rr.TimeRangeBoundary.cursor_relative(seconds=-PERSON_TRAIL_S),
                end=rr.TimeRangeBoundary.cursor_relative(),
            )
        ]
    # Straight down from 1.5 room spans up, tilted a hair toward -y so the orbit is defined;
    # eye_up along +y puts +y up and +x to the right on the screen.
    top = rrb.Spatial3DView(
        name="room from above: dose red 0 % to green 100 %, grey not requested",
        origin="world",
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=(cx, cy - 0.01 * span, 1.5 * span),
            look_target=(cx, cy, 0.0),
            eye_up=(0.0, 1.0, 0.0),
        ),
        overrides=trails,
    )
    follow = rrb.Spatial3DView(
        name="following the robot",
        origin="world",
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=(cx - 3.0, cy - 3.0, 3.0),
            look_target=(cx, cy, 0.5),
            eye_up=(0.0, 0.0, 1.0),
            tracking_entity=base_entity,
        ),
        overrides=trails,
    )
    images = [rrb.Spatial2DView(name=c, origin=f"cameras/{entity(c)}") for c in cameras]
    status = rrb.TextDocumentView(name="now", origin="robot/status")
    log = rrb.TextLogView(
        name="events, violations, subtasks", origin="/", contents=["log/**", "robot/subtask"]
    )
    plots = rrb.Tabs(
        rrb.TimeSeriesView(name="lamp on", origin="robot/lamp_on"),
        rrb.TimeSeriesView(name="dose", origin="dose"),
        rrb.StateTimelineView(name="FSM state", origin="robot/fsm_state"),
        rrb.TimeSeriesView(name="GAT (timeline gat_iteration)", origin="gat"),
    )
    right = rrb.Vertical(
        rrb.Horizontal(*images, status) if images else status,
        log,
        plots,
        row_shares=[2, 2, 2],
    )
    layout = rrb.Horizontal(
        rrb.Vertical(top, follow, row_shares=[3, 2]), right, column_shares=[3, 2]
    )
    return rrb.Blueprint(
        layout,
        rrb.TimePanel(timeline=SIM_TIMELINE, playback_speed=PLAYBACK_SPEED, state="collapsed"),
        collapse_panels=True,
    )
