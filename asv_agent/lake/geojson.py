"""Reading polygons from GeoJSON (RFC 7946: WGS84 longitude/latitude, in degrees).

Everything read here is checked at the edge: a bad file raises `InputError` naming the file, the
feature and the problem. Polygons come back as shapely geometries in lon/lat.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, shape
from shapely.validation import explain_validity

from asv_agent.errors import InputError

AreaGeometry = Polygon | MultiPolygon

_GEOMETRY_TYPES = {
    "Point",
    "MultiPoint",
    "LineString",
    "MultiLineString",
    "Polygon",
    "MultiPolygon",
    "GeometryCollection",
}
_WGS84_CRS_NAMES = {
    "urn:ogc:def:crs:OGC:1.3:CRS84",
    "urn:ogc:def:crs:OGC::CRS84",
    "urn:ogc:def:crs:EPSG::4326",
    "EPSG:4326",
}


@dataclass(frozen=True)
class AreaFeature:
    """One polygonal feature of a GeoJSON file: its geometry (lon/lat) and its properties."""

    geometry: AreaGeometry
    properties: dict[str, Any]
    field: str  # where it sits in the file, for messages: "features[3]"


def read_geojson(path: str | Path) -> dict[str, Any]:
    """Parse a GeoJSON file into a dict, or raise `InputError` saying why it cannot be read."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(source, f"cannot read the file ({error.strerror or error})") from None
    except UnicodeDecodeError:
        raise InputError(source, "not UTF-8 text") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        problem = f"not valid JSON ({error.msg} at line {error.lineno}, column {error.colno})"
        raise InputError(source, problem) from None
    if not isinstance(document, dict) or "type" not in document:
        raise InputError(source, "not a GeoJSON object (no 'type' member)")
    _check_crs(document, source)
    return document


def area_features(document: dict[str, Any], source: str) -> list[AreaFeature]:
    """The polygonal features of a GeoJSON document, each checked (see `check_area`).

    A FeatureCollection, a single Feature or a bare geometry are all accepted. Anything that is
    not a Polygon or MultiPolygon is an error: a shoreline or a zone is an area.
    """
    found = list(_features(document, source))
    if not found:
        raise InputError(source, "contains no feature", field="features")
    areas = []
    for field, geometry_field, geometry_json, properties in found:
        geometry = _to_shapely(geometry_json, source, geometry_field)
        areas.append(AreaFeature(geometry, properties, field))
    return areas


def check_area(geometry: object, source: str, field: str | None = None) -> AreaGeometry:
    """Check that a lon/lat geometry is a non-empty, valid (Multi)Polygon within WGS84's range."""
    if not isinstance(geometry, Polygon | MultiPolygon):
        kind = getattr(geometry, "geom_type", type(geometry).__name__)
        raise InputError(source, f"is a {kind}, expected a Polygon or MultiPolygon", field)
    if geometry.is_empty:
        raise InputError(source, "the polygon is empty", field)
    coords = shapely.get_coordinates(geometry)
    if not np.isfinite(coords).all():
        raise InputError(source, "a coordinate is not a finite number", field)
    out_of_range = (np.abs(coords[:, 0]) > 180.0) | (np.abs(coords[:, 1]) > 90.0)
    if out_of_range.any():
        lon, lat = coords[out_of_range.argmax()]
        problem = (
            f"coordinate ({lon:.10g}, {lat:.10g}) is out of range: GeoJSON is "
            "[longitude −180…180, latitude −90…90] in degrees"
        )
        raise InputError(source, problem, field)
    if not geometry.is_valid:
        raise InputError(source, f"the polygon is not valid: {_validity(geometry)}", field)
    if geometry.area == 0.0:
        raise InputError(source, "the polygon has no area", field)
    return geometry


def _validity(geometry: AreaGeometry) -> str:
    # GEOS says "Self-intersection[-57.34 -25.35]"; say where in GeoJSON's own order and style.
    reason = explain_validity(geometry)
    match = re.fullmatch(r"(.*)\[(\S+) (\S+)\]", reason)
    return f"{match[1]} at ({match[2]}, {match[3]})" if match else reason


def _check_crs(document: dict[str, Any], source: str) -> None:
    # RFC 7946 dropped `crs`; old files may still name one. Anything but WGS84 lon/lat is refused
    # rather than misread.
    crs = document.get("crs")
    if crs is None:
        return
    properties = crs.get("properties") if isinstance(crs, dict) else None
    name = properties.get("name") if isinstance(properties, dict) else None
    if name not in _WGS84_CRS_NAMES:
        problem = f"CRS {name or crs!r} is not supported; use WGS84 longitude/latitude (RFC 7946)"
        raise InputError(source, problem, field="crs")


def _features(
    document: dict[str, Any], source: str
) -> Iterator[tuple[str, str, Any, dict[str, Any]]]:
    """(feature's field, geometry's field, geometry, properties) of every feature."""
    kind = document.get("type")
    if kind == "FeatureCollection":
        features = document.get("features")
        if not isinstance(features, list):
            raise InputError(source, "must be a list", field="features")
        for index, feature in enumerate(features):
            yield _feature(feature, source, f"features[{index}]")
    elif kind == "Feature":
        yield _feature(document, source, "feature")
    elif kind in _GEOMETRY_TYPES:
        yield "geometry", "geometry", document, {}
    else:
        raise InputError(source, f"unknown GeoJSON type {kind!r}", field="type")


def _feature(feature: object, source: str, field: str) -> tuple[str, str, Any, dict[str, Any]]:
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        raise InputError(source, "is not a GeoJSON Feature", field)
    properties = feature.get("properties") or {}
    if not isinstance(properties, dict):
        raise InputError(source, "must be an object", f"{field}.properties")
    return field, f"{field}.geometry", feature.get("geometry"), properties


def _to_shapely(geometry_json: object, source: str, field: str) -> AreaGeometry:
    if not isinstance(geometry_json, dict):
        raise InputError(source, "is missing or not a GeoJSON geometry", field)
    kind = geometry_json.get("type")
    if kind not in ("Polygon", "MultiPolygon"):
        raise InputError(source, f"is a {kind}, expected a Polygon or MultiPolygon", field)
    try:
        geometry = shape(geometry_json)
    except (ValueError, TypeError, IndexError, AttributeError, shapely.errors.ShapelyError) as e:
        raise InputError(source, f"malformed coordinates ({e})", f"{field}.coordinates") from None
    return check_area(geometry, source, field)
