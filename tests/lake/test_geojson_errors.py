"""Bad shoreline and zone files are refused with a message naming the file, field and problem."""

from __future__ import annotations

import json

import pytest

from asv_agent.errors import InputError
from asv_agent.lake.importance import load_importance_zones
from asv_agent.lake.shoreline import load_shoreline

SQUARE = [[-57.38, -25.35], [-57.30, -25.35], [-57.30, -25.26], [-57.38, -25.26], [-57.38, -25.35]]


def polygon(rings):
    return {"type": "Polygon", "coordinates": rings}


def collection(*geometries, properties=None):
    features = [
        {"type": "Feature", "properties": properties or {}, "geometry": g} for g in geometries
    ]
    return {"type": "FeatureCollection", "features": features}


def write(tmp_path, document, name="lake.geojson"):
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return path


def refused(path, loader=load_shoreline) -> InputError:
    with pytest.raises(InputError) as caught:
        loader(path)
    assert caught.value.source == str(path)
    return caught.value


def test_a_valid_polygon_is_read_as_lon_lat(tmp_path):
    shore = load_shoreline(write(tmp_path, collection(polygon([SQUARE]))))
    assert shore.bounds == pytest.approx((-57.38, -25.35, -57.30, -25.26))


def test_a_bare_geometry_or_a_single_feature_is_accepted(tmp_path):
    bare = load_shoreline(write(tmp_path, polygon([SQUARE]), "bare.geojson"))
    one = {"type": "Feature", "properties": None, "geometry": polygon([SQUARE])}
    assert load_shoreline(write(tmp_path, one, "one.geojson")).equals(bare)


@pytest.mark.parametrize(
    "geometry",
    [
        {"type": "LineString", "coordinates": SQUARE},
        {"type": "Point", "coordinates": [-57.35, -25.3]},
    ],
)
def test_a_geometry_that_is_not_a_polygon_is_refused(tmp_path, geometry):
    error = refused(write(tmp_path, collection(geometry)))
    assert error.field == "features[0].geometry"
    assert "expected a Polygon or MultiPolygon" in error.problem


def test_a_self_intersecting_polygon_is_refused(tmp_path):
    bowtie = [
        [-57.38, -25.35],
        [-57.30, -25.26],
        [-57.30, -25.35],
        [-57.38, -25.26],
        [-57.38, -25.35],
    ]
    error = refused(write(tmp_path, collection(polygon([bowtie]))))
    assert "not valid" in error.problem and "Self-intersection" in error.problem


def test_an_empty_polygon_is_refused(tmp_path):
    error = refused(write(tmp_path, collection(polygon([]))))
    assert "empty" in error.problem


def test_a_polygon_without_area_is_refused(tmp_path):
    flat = [[-57.38, -25.35], [-57.30, -25.35], [-57.34, -25.35], [-57.38, -25.35]]
    error = refused(write(tmp_path, collection(polygon([flat]))))
    assert "area" in error.problem or "not valid" in error.problem


def test_coordinates_out_of_range_are_refused(tmp_path):
    # A polygon written in projected metres by mistake.
    metres = [[460000, 7195000], [470000, 7195000], [470000, 7208000], [460000, 7195000]]
    error = refused(write(tmp_path, collection(polygon([metres]))))
    assert "out of range" in error.problem and "longitude" in error.problem


def test_a_ring_with_too_few_points_is_refused(tmp_path):
    error = refused(write(tmp_path, collection(polygon([SQUARE[:2]]))))
    assert error.field == "features[0].geometry.coordinates"


def test_a_feature_without_geometry_is_refused(tmp_path):
    document = {"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": None}]}
    error = refused(write(tmp_path, document))
    assert error.field == "features[0].geometry"


def test_an_empty_collection_is_refused(tmp_path):
    error = refused(write(tmp_path, {"type": "FeatureCollection", "features": []}))
    assert "no feature" in error.problem


def test_a_file_that_is_not_json_is_refused_with_the_line(tmp_path):
    error = refused(write(tmp_path, '{"type": "FeatureCollection",\n  "features": [}'))
    assert "not valid JSON" in error.problem and "line 2" in error.problem


def test_json_that_is_not_geojson_is_refused(tmp_path):
    assert "GeoJSON" in refused(write(tmp_path, [1, 2, 3])).problem
    assert "unknown GeoJSON type" in refused(write(tmp_path, {"type": "Lake"})).problem


def test_a_crs_other_than_wgs84_is_refused(tmp_path):
    document = collection(polygon([SQUARE]))
    document["crs"] = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32721"}}
    assert refused(write(tmp_path, document)).field == "crs"


def test_a_missing_file_is_refused(tmp_path):
    assert "cannot read" in refused(tmp_path / "nowhere.geojson").problem


def test_a_lake_the_size_of_a_continent_is_refused(tmp_path):
    huge = [[-70, -40], [-40, -40], [-40, -10], [-70, -10], [-70, -40]]
    from asv_agent.lake.shoreline import grid_from_shoreline

    with pytest.raises(InputError, match="is this really a lake"):
        grid_from_shoreline(load_shoreline(write(tmp_path, collection(polygon([huge])))))


@pytest.mark.parametrize("level", [None, 300, -1, "high", True, 2.5])
def test_an_importance_zone_needs_an_integer_level_0_to_255(tmp_path, level):
    properties = {} if level is None else {"level": level}
    path = write(tmp_path, collection(polygon([SQUARE]), properties=properties), "zones.geojson")
    error = refused(path, load_importance_zones)
    assert error.field == "features[0].properties.level"
