"""The vision system: from the robot's own sensors to detected objects and measured planes.

Modules, in pipeline order: :mod:`~gat_sim.perception.sensing` (depth frames and their noise
model), :mod:`~gat_sim.perception.depth_filter` (edge-preserving smoothing of a frame),
:mod:`~gat_sim.perception.detection` (detection and instance segmentation through an
error model), :mod:`~gat_sim.perception.clouds` (back-projection, fusion, one cloud per object),
:mod:`~gat_sim.perception.planes` (RANSAC planes), :mod:`~gat_sim.perception.naming` (part names),
:mod:`~gat_sim.perception.viewpoints` (next-best view) and :mod:`~gat_sim.perception.perceiver`
(the stages together). Geometry always comes from the measured point clouds, never from the
catalog's templates; the dose is judged on the true surfaces.
"""

from gat_sim.perception.clouds import FusedCloud, FusionConfig, ObjectTracks, Track, ViewCloud
from gat_sim.perception.depth_filter import DepthFilterConfig, smooth_depth
from gat_sim.perception.detection import Detection, Detector, DetectorConfig
from gat_sim.perception.naming import name_planes
from gat_sim.perception.perceiver import PerceivedObject, Perceiver, PerceiverConfig
from gat_sim.perception.planes import MeasuredPlane, PlaneFitConfig, PlaneRejection, fit_planes
from gat_sim.perception.sensing import DepthFrame, DepthNoiseModel, DepthSensor, Intrinsics
from gat_sim.perception.viewpoints import NBVConfig, NextBestView, Region, ViewPose

__all__ = [
    "DepthFilterConfig",
    "DepthFrame",
    "DepthNoiseModel",
    "DepthSensor",
    "Detection",
    "Detector",
    "DetectorConfig",
    "FusedCloud",
    "FusionConfig",
    "Intrinsics",
    "MeasuredPlane",
    "NBVConfig",
    "NextBestView",
    "ObjectTracks",
    "PerceivedObject",
    "Perceiver",
    "PerceiverConfig",
    "PlaneFitConfig",
    "PlaneRejection",
    "Region",
    "Track",
    "ViewCloud",
    "ViewPose",
    "fit_planes",
    "name_planes",
    "smooth_depth",
]
