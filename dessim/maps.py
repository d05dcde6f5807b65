"""Real sites from maps: OpenStreetMap (XML or PBF, by pyosmium) and GeoJSON footprints.

Buildings become ``building`` obstacles (docs/formats.md "Obstacles"): every area tagged
``building`` (closed ways and multipolygon relations, holes kept) and every
``building:part`` volume (it overlaps its building; their union counts, and a part's
``min_height`` is ignored: it is extruded from the ground). Heights, in this order:

1. the ``height`` tag (metres; a value in feet, ``40'`` or ``40 ft``, is converted);
2. ``building:levels`` × :data:`STOREY_HEIGHT` m;
3. :data:`DEFAULT_HEIGHT` m.

``height`` overrides all three for every building. Longitude and latitude are projected
to a local east-north frame in metres with pyproj, an azimuthal equidistant projection
(:func:`local_crs`) around the origin (by default the centre of the selection); the
scenario records it (``frame``), so positions turn back into latitude and longitude.
The selection is a bounding box (south, west, north, east in degrees) or the buildings
whose footprint comes within ``within`` metres of the origin. A footprint that is not
valid is repaired (shapely's ``make_valid``, keeping its polygons); one that has no area
left is refused.

The data is © OpenStreetMap contributors, under the ODbL 1.0: every scenario written
from it says so in its header. Units: metres, degrees.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, shape

from dessim.errors import InputError
from dessim.scenario import Frame, Obstacle

#: Metres per storey for ``building:levels`` (a common residential storey with its slab).
STOREY_HEIGHT = 3.0
#: Metres of a building with neither ``height`` nor ``building:levels``.
DEFAULT_HEIGHT = 10.0
#: The clearances (m) an imported scenario gives the carrier and the UAVs.
CARRIER_CLEARANCE = 1.0
UAV_CLEARANCE = 2.0
#: The licence line every scenario made from OpenStreetMap data carries.
ODBL_CREDIT = (
    "Map data © OpenStreetMap contributors, under the ODbL 1.0 (openstreetmap.org/copyright)"
)

_FEET = re.compile(r"^\s*([0-9]+(?:\.[0-9]+)?)\s*(?:'|ft|feet)\s*$")
_METRES = re.compile(r"^\s*([0-9]+(?:\.[0-9]+)?)\s*(?:m|metres|meters)?\s*$")


@dataclass(frozen=True)
class Footprint:
    """One building as read: its lon/lat polygon, tags and source id."""

    polygon: Polygon | MultiPolygon
    tags: dict[str, str]
    ident: str


@dataclass(frozen=True)
class MapSite:
    """Imported obstacles, the frame, and what the header should say."""

    obstacles: tuple[Obstacle, ...]
    frame: Frame
    counts: dict[str, int]


def parse_height(text: str | None) -> float | None:
    """Metres from a ``height`` tag (``12``, ``12.5 m``, ``40'``, ``40 ft``), or None."""
    if text is None:
        return None
    feet = _FEET.match(text)
    if feet:
        return float(feet.group(1)) * 0.3048
    metres = _METRES.match(text.replace(",", "."))
    return float(metres.group(1)) if metres else None


def building_height(
    tags: dict[str, str], storey: float = STOREY_HEIGHT, default: float = DEFAULT_HEIGHT
) -> tuple[float, str]:
    """A building's height (m) and where it came from (``height``, ``levels``, ``default``)."""
    height = parse_height(tags.get("height"))
    if height is not None and height > 0.0:
        return height, "height"
    try:
        levels = float(tags.get("building:levels", ""))
    except ValueError:
        levels = 0.0
    if math.isfinite(levels) and levels > 0.0:
        return levels * storey, "levels"
    return default, "default"


def read_osm(path: str | Path) -> list[Footprint]:
    """Every ``building`` and ``building:part`` area of an OSM XML or PBF file."""
    import osmium

    factory = osmium.geom.WKBFactory()
    found: list[Footprint] = []
    try:
        processor = (
            osmium.FileProcessor(str(path))
            .with_areas()
            .with_filter(osmium.filter.KeyFilter("building", "building:part"))
        )
        for item in processor:
            if not isinstance(item, osmium.osm.Area):
                continue
            tags = {tag.k: tag.v for tag in item.tags}
            if tags.get("building", tags.get("building:part")) == "no":
                continue
            try:
                geometry = shapely.from_wkb(bytes.fromhex(factory.create_multipolygon(item)))
            except RuntimeError:
                continue  # an area whose rings osmium could not assemble (incomplete data)
            kind = "way" if item.from_way() else "relation"
            found.append(Footprint(geometry, tags, f"{kind}/{item.orig_id()}"))
    except (RuntimeError, OSError) as error:
        raise InputError(str(path), f"cannot read the map: {error}") from None
    return found


def read_geojson(path: str | Path, height_property: str = "height") -> list[Footprint]:
    """Every Polygon or MultiPolygon feature of a GeoJSON file (longitude, latitude);
    ``height_property`` is read as the ``height`` tag, ``building:levels`` too if present."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        features = data["features"] if data.get("type") == "FeatureCollection" else [data]
    except (OSError, ValueError, KeyError, AttributeError, TypeError) as error:
        raise InputError(str(path), f"is not a GeoJSON feature collection: {error}") from None
    found = []
    for index, feature in enumerate(features):
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        if not geometry or geometry.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        props = feature.get("properties") or {}
        tags = {"building": "yes"}
        if props.get(height_property) is not None:
            tags["height"] = str(props[height_property])
        if props.get("building:levels") is not None:
            tags["building:levels"] = str(props["building:levels"])
        try:
            polygon = shape(geometry)
        except (ValueError, TypeError, AttributeError) as error:
            raise InputError(str(path), f"features[{index}]: bad geometry: {error}") from None
        found.append(Footprint(polygon, tags, f"features[{index}]"))
    return found


def local_crs(origin: tuple[float, float]) -> str:
    """The PROJ string of the local east-north frame in metres around (lat, lon)."""
    lat, lon = float(origin[0]), float(origin[1])
    return f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"


def build_site(
    footprints: Sequence[Footprint],
    source: str,
    *,
    origin: tuple[float, float] | None = None,
    bbox: tuple[float, float, float, float] | None = None,
    within: float | None = None,
    storey: float = STOREY_HEIGHT,
    default: float = DEFAULT_HEIGHT,
    height: float | None = None,
) -> MapSite:
    """The selected footprints, projected to metres around the origin, as obstacles."""
    from pyproj import Transformer

    if not footprints:
        raise InputError(source, "has no building (no area tagged building or building:part)")
    bounds = np.array([f.polygon.bounds for f in footprints])  # lon/lat
    data_box = (bounds[:, 1].min(), bounds[:, 0].min(), bounds[:, 3].max(), bounds[:, 2].max())
    if bbox is not None:
        south, west, north, east = bbox
        centres = [f.polygon.representative_point() for f in footprints]
        footprints = [
            f
            for f, c in zip(footprints, centres, strict=True)
            if south <= c.y <= north and west <= c.x <= east
        ]
        if not footprints:
            raise InputError(source, f"has no building inside the bounding box {list(bbox)}")
    if origin is None:
        box = bbox if bbox is not None else data_box
        origin = (float(box[0] + box[2]) / 2.0, float(box[1] + box[3]) / 2.0)
    south, west, north, east = data_box
    if not (south <= origin[0] <= north and west <= origin[1] <= east):
        raise InputError(
            source,
            f"the origin {list(origin)} is outside the data (lat {south:.6f} to {north:.6f}, "
            f"lon {west:.6f} to {east:.6f})",
        )
    crs = local_crs(origin)
    project = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    obstacles: list[Obstacle] = []
    counts = {"height": 0, "levels": 0, "default": 0, "override": 0, "parts": 0}
    for footprint in footprints:
        local = shapely.transform(
            footprint.polygon, lambda xy: np.column_stack(project.transform(xy[:, 0], xy[:, 1]))
        )
        if within is not None and local.distance(shapely.Point(0.0, 0.0)) > within:
            continue
        if not local.is_valid:
            local = shapely.make_valid(local)
        polygons = [
            p for p in getattr(local, "geoms", [local]) if isinstance(p, Polygon) and p.area > 1e-6
        ]
        # Millimetres: no sliver edges; a part with no area left at that precision goes.
        snapped = [shapely.set_precision(polygon, 1e-3) for polygon in polygons]
        parts = [
            part
            for polygon in snapped
            for part in getattr(polygon, "geoms", [polygon])
            if isinstance(part, Polygon) and part.area > 1e-6
        ]
        if not parts:
            raise InputError(
                source, f"{footprint.ident}: the footprint cannot be repaired (it has no area)"
            )
        if height is not None:
            value, origin_of = height, "override"
        else:
            value, origin_of = building_height(footprint.tags, storey, default)
        counts[origin_of] += 1
        if "building:part" in footprint.tags and "building" not in footprint.tags:
            counts["parts"] += 1
        for part in parts:
            shell = tuple((float(x), float(y)) for x, y in list(part.exterior.coords)[:-1])
            holes = tuple(
                tuple((float(x), float(y)) for x, y in list(ring.coords)[:-1])
                for ring in part.interiors
            )
            obstacles.append(Obstacle(shell, float(value), "building", holes))
    if not obstacles:
        raise InputError(source, f"has no building within {within:g} m of the origin")
    counts["buildings"] = sum(counts[k] for k in ("height", "levels", "default", "override"))
    counts["obstacles"] = len(obstacles)
    return MapSite(tuple(obstacles), Frame((float(origin[0]), float(origin[1])), crs), counts)


def site_tasks(
    obstacles: Sequence[Obstacle], count: int, seed: int, above: float = 5.0, range_: float = 500.0
) -> list[tuple[float, float, float]]:
    """``count`` rooftop inspection tasks: ``above`` m over a point inside a building
    picked at random (seeded), among buildings lower than half the range."""
    rng = np.random.default_rng(seed)
    low = [o for o in obstacles if o.height + above < range_ / 2.0]
    if not low:
        raise InputError("tasks", "no building is low enough for a rooftop task")
    picks = rng.choice(len(low), size=count, replace=count > len(low))
    tasks = []
    for index in picks.tolist():
        point = Polygon(low[index].polygon, low[index].holes).representative_point()
        tasks.append((round(point.x, 3), round(point.y, 3), low[index].height + above))
    return tasks


def reachable_tasks(
    site: MapSite, count: int, seed: int, range_: float, start: tuple[float, float]
) -> list[tuple[float, float, float]]:
    """:func:`site_tasks` drawn until ``count`` of them pass the scenario's reach check
    (:func:`dessim.obstacles.task_problems`, with the importer's clearances; the fields
    built once)."""
    from dessim.obstacles import SiteCheck, check_span

    candidates = site_tasks(site.obstacles, 4 * count, seed, range_=range_)
    span = check_span(start, candidates, range_)
    check = SiteCheck(site.obstacles, CARRIER_CLEARANCE, UAV_CLEARANCE, start, span)
    kept: list[tuple[float, float, float]] = []
    for task in candidates:
        if check.inside_problem(0, task) is None and check.reach_problem(0, task, range_) is None:
            kept.append(task)
            if len(kept) == count:
                return kept
    raise InputError("tasks", f"found only {len(kept)} reachable rooftop tasks of {count}")


def free_start(obstacles: Sequence[Obstacle], clearance: float = 0.0) -> tuple[float, float]:
    """The point nearest the origin farther than ``clearance`` (m, the carrier's) and a
    tenth of a metre from every building (the carrier's start)."""
    union = shapely.union_all([Polygon(o.polygon, o.holes) for o in obstacles])
    origin = shapely.Point(0.0, 0.0)
    margin = clearance + 0.1
    if union.distance(origin) > margin:
        return (0.0, 0.0)
    boundary = union.boundary
    nearest = boundary.interpolate(boundary.project(origin))
    for step in (0.5, 1.0, 2.0, 5.0):
        for angle in np.linspace(0.0, math.tau, 16, endpoint=False):
            x = nearest.x + (margin + step) * math.cos(angle)
            y = nearest.y + (margin + step) * math.sin(angle)
            if union.distance(shapely.Point(x, y)) > margin:
                return (round(x, 3), round(y, 3))
    raise InputError("origin", "found no free ground near the origin for the carrier")


def scenario_data(site: MapSite, name: str, tasks: int, seed: int, range_: float) -> dict[str, Any]:
    """A scenario mapping on the site: the carrier at the free point nearest the origin,
    ``tasks`` rooftop tasks the carrier's UAVs can reach, the paper's Fig. 7 rates."""
    start = free_start(site.obstacles, CARRIER_CLEARANCE)
    return {
        "name": name,
        "frame": {"origin": list(site.frame.origin), "crs": site.frame.crs},
        "carrier": {
            "start": list(start),
            "heading": 0.0,
            "max_speed": 2.0,
            "acceleration": 1.0,
            "turn_rate": 1.0,
            "unload_time": 4.0,
            "clearance": CARRIER_CLEARANCE,
        },
        "uav": {"speed": 10.0, "range": range_, "clearance": UAV_CLEARANCE},
        "tasks": [list(t) for t in reachable_tasks(site, tasks, seed, range_, start)],
        "obstacles": [
            {
                "kind": o.kind,
                "height": o.height,
                "polygon": [list(p) for p in o.polygon],
                **({"holes": [[list(p) for p in h] for h in o.holes]} if o.holes else {}),
            }
            for o in site.obstacles
        ],
    }
