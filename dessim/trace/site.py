"""The site in the 3D panel: obstacles as extruded prisms, and the mission's paths.

Each obstacle is a prism drawn as one Foxglove ``TriangleListPrimitive`` in the frame
``world`` (metres): its roof and floor triangulated by shapely's constrained Delaunay
triangulation (holes kept), and two triangles per wall edge. Buildings are opaque grey,
``no_fly`` zones translucent red volumes, ``no_drive`` areas flat translucent blue; an
unbounded height is drawn :data:`UNBOUNDED_DRAWN` times the UAV range high. The planned
carrier legs (their polylines around the obstacles) and every planned flight path
(around or over them) are line strips (:func:`dessim.paths.mission_paths`). Only
scenarios with obstacles get these entities, so traces without them are unchanged.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import shapely
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp
from shapely.geometry import Polygon

from dessim.display import OBSTACLE_COLOURS
from dessim.paths import mission_paths
from dessim.plan import Plan, Stop
from dessim.scenario import Obstacle, Scenario
from dessim.trace.schema import WORLD

COLOURS = {kind: Color(r=r, g=g, b=b, a=a) for kind, (r, g, b, a) in OBSTACLE_COLOURS.items()}
LEG_PATH = Color(r=0.9, g=0.9, b=0.3, a=1.0)
FLIGHT_PATH = Color(r=0.2, g=0.8, b=1.0, a=0.6)
#: Height drawn for an unbounded obstacle, in UAV ranges.
UNBOUNDED_DRAWN = 1.0
#: Height (m) drawn for a ``no_drive`` area, whatever its height.
FLAT = 0.05


def _origin() -> Pose:
    return Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(w=1.0))


def prism_triangles(obstacle: Obstacle, height: float) -> list[tuple[float, float, float]]:
    """The prism's surface as a triangle list (each 3 points one triangle), metres."""
    footprint = Polygon(obstacle.polygon, obstacle.holes)
    triangles: list[tuple[float, float, float]] = []
    for triangle in shapely.constrained_delaunay_triangles(footprint).geoms:
        corners = list(triangle.exterior.coords)[:3]
        for z in (0.0, height):
            triangles.extend((x, y, z) for x, y in corners)
    for ring in [footprint.exterior, *footprint.interiors]:
        coords = list(ring.coords)
        for (ax, ay), (bx, by) in itertools.pairwise(coords):
            triangles += [(ax, ay, 0.0), (bx, by, 0.0), (bx, by, height)]
            triangles += [(ax, ay, 0.0), (bx, by, height), (ax, ay, height)]
    return triangles


def drawn_height(scenario: Scenario, obstacle: Obstacle) -> float:
    if obstacle.kind == "no_drive":
        return FLAT
    if math.isinf(obstacle.height):
        return UNBOUNDED_DRAWN * scenario.uav.range
    return obstacle.height


def site_entities(scenario: Scenario, stops: Sequence[Stop], now: Timestamp) -> list[SceneEntity]:
    """The obstacles, the legs' polylines and the flights' paths (none without obstacles)."""
    if not scenario.obstacles:
        return []
    paths = mission_paths(scenario, Plan(scenario.name, "trace", tuple(stops)))
    if paths is None:
        return []
    obstacles = SceneEntity(timestamp=now, frame_id=WORLD, id="obstacles")
    for obstacle in scenario.obstacles:
        points = prism_triangles(obstacle, drawn_height(scenario, obstacle))
        obstacles.triangles.append(
            TriangleListPrimitive(
                pose=_origin(),
                points=[Point3(x=x, y=y, z=z) for x, y, z in points],
                color=COLOURS[obstacle.kind],
            )
        )
    routes = SceneEntity(timestamp=now, frame_id=WORLD, id="paths")
    legs = list(paths["legs"])
    if paths["return_leg"] is not None:
        legs.append(paths["return_leg"])
    strips = [(leg, LEG_PATH, 0.2) for leg in legs]
    for flight in paths["flights"]:
        strips.append((flight["out"], FLIGHT_PATH, 0.08))
        if "back" in flight:
            strips.append((flight["back"], FLIGHT_PATH, 0.08))
    for strip, colour, thickness in strips:
        array = np.asarray(strip, dtype=float)
        if array.shape[1] == 2:
            array = np.column_stack([array, np.full(len(array), 0.1)])
        routes.lines.append(
            LinePrimitive(
                type=LinePrimitive.LINE_STRIP,
                pose=_origin(),
                thickness=thickness,
                points=[Point3(x=x, y=y, z=z) for x, y, z in array.tolist()],
                color=colour,
            )
        )
    return [obstacles, routes]
