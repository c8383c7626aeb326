"""The report of one flown mission: figures, the metrics table, one HTML page, GIS exports.

`write_mission_report(track, folder)` writes, for a `FlownTrack` (from a mission log or a
telemetry log):

| file | what |
|---|---|
| `report.html` | one self-contained page: everything below, images embedded as data URIs |
| `trajectory.png` | the reported positions and the cells visited, on the lake |
| `visits.png` | visits per cell |
| `idleness.png` | idleness per cell: its mean over the mission, and at the end |
| `sensors.png` | each sensor's mean value per cell (only when there are samples) |
| `metrics.md`, `metrics.json` | the SPEC's metrics and the mission's counters |
| `track.geojson` | the track (LineString), the cells visited (LineString), the samples (Points) |
| `track.gpx` | GPX 1.1: the track (trkpt, with times when known) and the executed waypoints (rte) |
| `waypoints.plan` | the executed waypoints as a QGroundControl plan, to fly the same legs again |

Figures need matplotlib (the `research` extra), imported when drawing.
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import io
import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from asv_agent import __version__
from asv_agent.errors import InputError
from asv_agent.replay.track import (
    FlownTrack,
    distance_m,
    idleness_maps,
    sensor_means,
    trajectory_metrics,
    visit_counts,
)
from asv_agent.report.files import write_atomically

MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_SURFACE_BOAT = 11
PLAN_SPEED_MPS = 2.0  # QGroundControl's planning speed, for its time estimates only
GPX_NS = "http://www.topografix.com/GPX/1/1"
DPI = 110


@dataclass(frozen=True)
class ReportSection:
    """An extra table for the HTML page (verification, counterfactual…)."""

    title: str
    rows: Sequence[Sequence[str]]
    header: Sequence[str] = ()
    text: str | None = None  # a paragraph above the table
    preformatted: str | None = None  # monospaced text below it


@dataclass
class ReportFiles:
    folder: Path
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def html(self) -> Path:
        return self.files["report.html"]


def write_mission_report(
    track: FlownTrack, folder: str | Path, sections: Sequence[ReportSection] = ()
) -> ReportFiles:
    """Write every file of the report into `folder` (created if needed)."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(
            str(folder), f"cannot create the report folder ({error.strerror})"
        ) from None
    out = ReportFiles(folder)
    metrics = report_metrics(track)
    figures = {
        "trajectory.png": draw_trajectory(track),
        "visits.png": draw_visits(track),
        "idleness.png": draw_idleness(track),
    }
    if track.samples:
        figures["sensors.png"] = draw_sensors(track)
    for name, png in figures.items():
        out.files[name] = _write(folder / name, png)
    texts = {
        "metrics.md": metrics_markdown(metrics),
        "metrics.json": json.dumps(metrics, indent=2, allow_nan=False, default=str) + "\n",
        "track.geojson": json.dumps(track_geojson(track), indent=1) + "\n",
        "track.gpx": track_gpx(track),
        "waypoints.plan": json.dumps(qgc_plan(track), indent=4) + "\n",
    }
    for name, text in texts.items():
        out.files[name] = _write(folder / name, text.encode())
    page = report_html(track, metrics, figures, sections, [n for n in texts if n != "metrics.json"])
    out.files["report.html"] = _write(folder / "report.html", page.encode())
    return out


# ---------------------------------------------------------------------- metrics


def report_metrics(track: FlownTrack) -> dict[str, Any]:
    """The metrics table as numbers (NaN and unknowns as None, so that it is valid JSON)."""
    values: dict[str, Any] = {
        "source": track.source,
        "kind": track.kind,
        "scenario": track.scenario.name,
        "policy": track.policy,
        **trajectory_metrics(track.scenario, track.cells),
        "distance_km": distance_m(track.points) / 1000.0,
        "duration_s": track.duration_s,
        "cells_visited": int(np.unique(track.cells).size),
        **track.counters,
    }
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in values.items()
    }


_LABELS = {
    "steps": ("steps", "{:d}"),
    "coverage": ("coverage κ", "{:.3f}"),
    "t_eff": ("T_eff", "{:.2f}"),
    "h_eff": ("H_eff", "{:.2f}"),
    "avg_idleness": ("average idleness", "{:.2f}"),
    "worst_idleness": ("worst idleness", "{:.0f}"),
    "reward": ("reward", "{:.1f}"),
    "cells_visited": ("distinct cells visited", "{:d}"),
    "distance_km": ("distance (km)", "{:.2f}"),
    "duration_s": ("duration", None),
}


def metrics_rows(metrics: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, value) rows: the SPEC's metrics, then distance, duration and the counters."""
    rows = []
    for key, (label, form) in _LABELS.items():
        value = metrics.get(key)
        if key == "duration_s":
            rows.append((label, _duration(value)))
        else:
            rows.append((label, "–" if value is None else form.format(value)))
    for key, value in metrics.items():
        if key not in _LABELS and isinstance(value, int) and not isinstance(value, bool):
            rows.append((key.replace("_", " "), str(value)))
    return rows


def metrics_markdown(metrics: dict[str, Any]) -> str:
    head = f"Metrics of {metrics['source']} ({metrics['kind']}) on {metrics['scenario']}"
    if metrics.get("policy"):
        head += f", policy {metrics['policy']}"
    lines = [head, "", "| metric | value |", "|---|---|"]
    lines += [f"| {label} | {value} |" for label, value in metrics_rows(metrics)]
    return "\n".join(lines) + "\n"


def _duration(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "–"
    whole = round(seconds)
    return f"{whole // 3600}:{whole % 3600 // 60:02d}:{whole % 60:02d}"


# ---------------------------------------------------------------------- figures


def _xy_km(track: FlownTrack, lat, lon) -> tuple[np.ndarray, np.ndarray]:
    x, y = track.scenario.grid.georef.project(np.asarray(lat, float), np.asarray(lon, float))
    return np.atleast_1d(x) / 1000.0, np.atleast_1d(y) / 1000.0


def _cell_centres_km(track: FlownTrack) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.divmod(track.cells, track.scenario.grid.shape[1])
    x, y = track.scenario.grid.georef.cell_centre_xy(rows, cols)
    return np.asarray(x) / 1000.0, np.asarray(y) / 1000.0


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=DPI, format="png")
    return buffer.getvalue()


def _title(track: FlownTrack) -> str:
    policy = f", {track.policy}" if track.policy else ""
    return f"{track.title}\n{track.scenario.name}{policy}, {track.steps} steps"


def draw_trajectory(track: FlownTrack) -> bytes:
    """The lake (importance in light grays), the reported positions and the cells visited."""
    from matplotlib.figure import Figure

    from asv_agent.report.heatmaps import draw_cell_values

    figure = Figure(figsize=(6.4, 7.6), layout="constrained")
    axes = figure.add_subplot()
    importance = track.scenario.importance.astype(float)
    draw_cell_values(axes, track.scenario, importance, "Greys", vmax=255.0 * 4)
    if track.points:
        x, y = _xy_km(track, [p.lat_deg for p in track.points], [p.lon_deg for p in track.points])
        axes.plot(x, y, color="#1f77b4", linewidth=2.6, alpha=0.45, label="reported positions")
    cx, cy = _cell_centres_km(track)
    axes.plot(cx, cy, color="#7f2704", linewidth=0.7, alpha=0.7)
    points = axes.scatter(
        cx, cy, c=np.arange(cx.size), cmap="plasma", s=9, zorder=3, label="cells visited"
    )
    axes.scatter(cx[:1], cy[:1], marker="^", s=90, color="#2ca02c", zorder=4, label="start")
    axes.scatter(cx[-1:], cy[-1:], marker="s", s=60, color="black", zorder=4, label="end")
    figure.colorbar(points, ax=axes, shrink=0.6, label="step")
    axes.legend(loc="lower left", fontsize="small", framealpha=0.9)
    axes.set_title(_title(track), fontsize="medium")
    return _png(figure)


def draw_visits(track: FlownTrack) -> bytes:
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from asv_agent.report.heatmaps import draw_cell_values

    counts = visit_counts(track.scenario, track.cells).astype(float)
    counts[track.scenario.grid.visitable & (counts == 0)] = np.nan  # never visited: no data
    figure = Figure(figsize=(5.0, 6.4), layout="constrained")
    axes = figure.add_subplot()
    vmax = float(np.nanmax(counts)) if np.isfinite(counts).any() else 1.0
    image = draw_cell_values(axes, track.scenario, counts, "inferno", vmax=vmax, vmin=0.0)
    colourbar = figure.colorbar(image, ax=axes, shrink=0.7, label="visits per cell (gray: never)")
    colourbar.ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    axes.set_title(_title(track), fontsize="medium")
    return _png(figure)


def draw_idleness(track: FlownTrack) -> bytes:
    from matplotlib.figure import Figure

    from asv_agent.report.heatmaps import draw_cell_values

    mean, final = idleness_maps(track.scenario, track.cells)
    figure = Figure(figsize=(9.0, 6.4), layout="constrained")
    panels = figure.subplots(1, 2)
    for axes, values, label in (
        (panels[0], mean, "mean idleness over the mission (steps)"),
        (panels[1], final, "idleness at the end (steps since the last visit)"),
    ):
        vmax = max(float(np.nanmax(values)), 1.0)
        image = draw_cell_values(axes, track.scenario, values, "magma", vmax=vmax)
        figure.colorbar(image, ax=axes, shrink=0.7, label=label, location="bottom")
    figure.suptitle(_title(track).replace("\n", ": "), fontsize="medium")
    return _png(figure)


def draw_sensors(track: FlownTrack) -> bytes:
    """One panel per sensor: the mean of its readings in each cell."""
    from matplotlib.figure import Figure

    from asv_agent.report.heatmaps import draw_cell_values

    maps = sensor_means(track)
    names = sorted(maps)
    n_cols = min(len(names), 3)
    n_rows = math.ceil(len(names) / n_cols)
    figure = Figure(figsize=(3.4 * n_cols, 4.6 * n_rows), layout="constrained")
    grid = figure.subplots(n_rows, n_cols, squeeze=False)
    for k, axes in enumerate(grid.ravel()):
        if k >= len(names):
            axes.set_axis_off()
            continue
        values = maps[names[k]]
        low, high = float(np.nanmin(values)), float(np.nanmax(values))
        if high <= low:
            low, high = low - 0.5, high + 0.5
        image = draw_cell_values(axes, track.scenario, values, "viridis", vmax=high, vmin=low)
        figure.colorbar(image, ax=axes, shrink=0.8, location="bottom")
        axes.set_title(names[k], fontsize="medium")
    figure.suptitle(f"{track.title}: mean reading per cell (gray: not sampled)", fontsize="medium")
    return _png(figure)


# ---------------------------------------------------------------------- exports


def _round(value: float) -> float:
    return round(float(value), 7)  # 1 cm: more digits only repeat the GPS noise


def _cell_centres_latlon(track: FlownTrack) -> list[tuple[float, float]]:
    rows, cols = np.divmod(track.cells, track.scenario.grid.shape[1])
    lat, lon = track.scenario.grid.georef.cell_centre_latlon(rows, cols)
    return list(zip(np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(), strict=True))


def _line_or_point(coordinates: list[list[float]]) -> dict[str, Any]:
    if len(coordinates) == 1:
        return {"type": "Point", "coordinates": coordinates[0]}
    return {"type": "LineString", "coordinates": coordinates}


def track_geojson(track: FlownTrack) -> dict[str, Any]:
    """RFC 7946 FeatureCollection (lon, lat order): the track, the cells, the samples."""
    features = []
    if track.points:
        features.append(
            {
                "type": "Feature",
                "geometry": _line_or_point(
                    [[_round(p.lon_deg), _round(p.lat_deg)] for p in track.points]
                ),
                "properties": {
                    "kind": "track",
                    "title": track.title,
                    "source": track.source,
                    "points": len(track.points),
                    "start_time_utc": _iso(track.start_time_unix_s),
                },
            }
        )
    n_cols = track.scenario.grid.shape[1]
    features.append(
        {
            "type": "Feature",
            "geometry": _line_or_point(
                [[_round(lon), _round(lat)] for lat, lon in _cell_centres_latlon(track)]
            ),
            "properties": {
                "kind": "cells",
                "scenario": track.scenario.name,
                "steps": track.steps,
                "cells": [list(divmod(int(c), n_cols)) for c in track.cells],
            },
        }
    )
    for sample in track.samples:
        if sample.lat_deg is None or sample.lon_deg is None:
            continue
        features.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "Point",
                    "coordinates": [_round(sample.lon_deg), _round(sample.lat_deg)],
                },
                "properties": {
                    "kind": "sample",
                    "step": sample.step,
                    "row": sample.row,
                    "col": sample.col,
                    "time_utc": _iso(sample.time_unix_s),
                    **sample.values,
                },
            }
        )
    return {"type": "FeatureCollection", "features": features}


def track_gpx(track: FlownTrack) -> str:
    """GPX 1.1: one track of the reported positions, one route of the executed waypoints."""
    ET.register_namespace("", GPX_NS)
    root = ET.Element(f"{{{GPX_NS}}}gpx", {"version": "1.1", "creator": f"asv-agent {__version__}"})
    metadata = ET.SubElement(root, f"{{{GPX_NS}}}metadata")
    ET.SubElement(metadata, f"{{{GPX_NS}}}name").text = track.title
    if (start := _iso(track.start_time_unix_s)) is not None:
        ET.SubElement(metadata, f"{{{GPX_NS}}}time").text = start
    if track.waypoints:
        route = ET.SubElement(root, f"{{{GPX_NS}}}rte")
        ET.SubElement(route, f"{{{GPX_NS}}}name").text = f"{track.title}: executed waypoints"
        for k, point in enumerate(track.waypoints, start=1):
            item = ET.SubElement(
                route, f"{{{GPX_NS}}}rtept", _latlon_attributes(point.lat_deg, point.lon_deg)
            )
            ET.SubElement(item, f"{{{GPX_NS}}}name").text = str(k)
    trk = ET.SubElement(root, f"{{{GPX_NS}}}trk")
    ET.SubElement(trk, f"{{{GPX_NS}}}name").text = track.title
    segment = ET.SubElement(trk, f"{{{GPX_NS}}}trkseg")
    for point in track.points:
        item = ET.SubElement(
            segment, f"{{{GPX_NS}}}trkpt", _latlon_attributes(point.lat_deg, point.lon_deg)
        )
        if (when := _iso(point.time_unix_s)) is not None:
            ET.SubElement(item, f"{{{GPX_NS}}}time").text = when
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _latlon_attributes(lat: float, lon: float) -> dict[str, str]:
    return {"lat": f"{lat:.7f}", "lon": f"{lon:.7f}"}


def qgc_plan(track: FlownTrack) -> dict[str, Any]:
    """A QGroundControl plan (file format version 1) of the executed waypoints, in order.

    Each is a NAV_WAYPOINT at altitude 0 relative to home (a boat); home is the first
    reported position. No geofence or rally points.
    """
    home = track.points[0] if track.points else (track.waypoints[0] if track.waypoints else None)
    items = [
        {
            "AMSLAltAboveTerrain": None,
            "Altitude": 0,
            "AltitudeMode": 1,
            "autoContinue": True,
            "command": MAV_CMD_NAV_WAYPOINT,
            "doJumpId": k,
            "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
            "params": [0, 0, 0, None, _round(p.lat_deg), _round(p.lon_deg), 0],
            "type": "SimpleItem",
        }
        for k, p in enumerate(track.waypoints, start=1)
    ]
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "asv-agent",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
            "vehicleType": MAV_TYPE_SURFACE_BOAT,
            "cruiseSpeed": PLAN_SPEED_MPS,
            "hoverSpeed": PLAN_SPEED_MPS,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": (
                [_round(home.lat_deg), _round(home.lon_deg), 0] if home is not None else [0, 0, 0]
            ),
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def _iso(unix_s: float | None) -> str | None:
    if unix_s is None:
        return None
    moment = dt.datetime.fromtimestamp(unix_s, dt.UTC)
    return moment.isoformat(timespec="milliseconds").replace("+00:00", "Z")


# ---------------------------------------------------------------------- HTML

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { padding: 0.25em 0.8em; border-bottom: 1px solid #e4e4e4; text-align: left; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; height: auto; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.meta { color: #555; }
"""


def _table(rows: Sequence[Sequence[str]], header: Sequence[str] = (), numbers=True) -> str:
    """A table; the columns after the first are right-aligned figures when `numbers`."""
    value_class = ' class="n"' if numbers else ""
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
    for row in rows:
        cells = [f"<td>{html.escape(str(row[0]))}</td>"]
        cells += [f"<td{value_class}>{html.escape(str(v))}</td>" for v in row[1:]]
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _image(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(alt)}">'


def report_html(
    track: FlownTrack,
    metrics: dict[str, Any],
    figures: dict[str, bytes],
    sections: Sequence[ReportSection],
    exports: Sequence[str],
) -> str:
    """The report page, self-contained: styles inline, figures as base64 data URIs."""
    e = html.escape
    started = _iso(track.start_time_unix_s)
    facts = [
        ("source", f"{track.source} ({track.kind})"),
        ("scenario", f"{track.scenario.name} (grid hash {track.scenario.hash[:12]}…)"),
        ("policy", track.policy or "– (not recorded)"),
        ("started", started or "– (no clock)"),
        ("report", f"asv-agent {__version__}"),
    ]
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{e(track.title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{e(track.title)}</h1>",
        _table(facts, numbers=False),
        "<h2>Metrics</h2>",
        _table(metrics_rows(metrics), ("metric", "value")),
        "<p class='meta'>The SPEC's metrics of the cells visited, the start at t = 0 and one "
        "step per cell entered after it.</p>",
    ]
    for section in sections:
        parts.append(f"<h2>{e(section.title)}</h2>")
        if section.text:
            parts.append(f"<p>{e(section.text)}</p>")
        if section.rows:
            parts.append(_table(section.rows, section.header))
        if section.preformatted:
            parts.append(f"<pre>{e(section.preformatted)}</pre>")
    captions = {
        "trajectory.png": "Trajectory",
        "visits.png": "Visits per cell",
        "idleness.png": "Idleness per cell",
        "sensors.png": "Sensors",
    }
    for name, png in figures.items():
        parts += [f"<h2>{captions.get(name, name)}</h2>", _image(png, captions.get(name, name))]
    if not track.samples:
        parts.append("<p class='meta'>No sensor samples in this log.</p>")
    if track.alerts:
        parts.append("<h2>Alerts</h2>")
        rows = [("–" if s is None else str(s), kind, message) for s, kind, message in track.alerts]
        parts.append(_table(rows, ("step", "kind", "message"), numbers=False))
    if track.notes:
        parts.append("<h2>Notes</h2><ul>")
        parts += [f"<li>{e(note)}</li>" for note in track.notes]
        parts.append("</ul>")
    parts.append("<h2>Files</h2><ul>")
    parts += [f'<li><a href="{e(name)}">{e(name)}</a></li>' for name in exports]
    parts.append("</ul></body></html>")
    return "\n".join(parts) + "\n"


def _write(path: Path, data: bytes) -> Path:
    """Whole files only: through a temporary file, so that a failed write leaves none half done."""
    return write_atomically(path, data, "the report")
