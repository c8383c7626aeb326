"""`asv-agent map show`: what a scenario's grid is, where it lies, and a PNG of it on the lake."""

from __future__ import annotations

import argparse
import sys


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "map",
        help="look at a scenario's lake grid",
        description="Commands about the georeferenced lake grid of a scenario.",
    )
    actions = parser.add_subparsers(dest="map_action", metavar="ACTION", required=True)
    show = actions.add_parser(
        "show",
        help="print a grid's shape, cells, area and georeference, and draw it as a PNG",
        description="Prints the grid's shape, visitable cells, area, importance levels and "
        "georeference (EPSG, origin, cell size, the lat/lon of its corners and centre), and "
        "writes a PNG of the cells on the lake with their importance levels.",
    )
    show.add_argument(
        "scenario",
        metavar="SCENARIO|FILE",
        help="a built-in scenario (ypacarai-homogeneous, ypacarai-nonhomogeneous), a YAML "
        "scenario, a GeoJSON shoreline or a 0/1 CSV grid",
    )
    show.add_argument("--out", metavar="PNG", help="where to write the map (./NAME-map.png)")
    show.set_defaults(func=run_show)


def run_show(args: argparse.Namespace) -> int:
    from asv_agent.report.lake_map import show_map

    try:
        show_map(args.scenario, args.out)
    except ModuleNotFoundError as error:
        if (error.name or "").partition(".")[0] != "matplotlib":
            raise
        hint = "pip install 'asv-agent[research]'"
        print(f"asv-agent: error: drawing the map needs matplotlib ({hint})", file=sys.stderr)
        return 1
    return 0
