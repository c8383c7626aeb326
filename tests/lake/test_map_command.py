"""`asv-agent map show`: the description, the PNG, and exit status 2 on bad input."""

from __future__ import annotations

import subprocess
import sys

import pytest

from asv_agent.cli.main import main
from asv_agent.lake.catalog import YPACARAI_SHORELINE

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_show_describes_the_builtin_grid_and_writes_the_png(tmp_path, capsys):
    out = tmp_path / "lake.png"
    assert main(["map", "show", "ypacarai-nonhomogeneous", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "25 rows × 19 columns" in text
    assert "EPSG:32721 (WGS 84 / UTM zone 21S)" in text
    assert "non-homogeneous" in text and "255:" in text
    for corner in ("NW", "NE", "SW", "SE"):
        assert corner in text
    assert f"map         {out}" in text
    assert out.read_bytes().startswith(PNG_MAGIC)


def test_show_writes_the_png_next_to_you_by_default(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["map", "show", "ypacarai-homogeneous"]) == 0
    assert "ypacarai-homogeneous-map.png" in capsys.readouterr().out
    assert (tmp_path / "ypacarai-homogeneous-map.png").read_bytes().startswith(PNG_MAGIC)


@pytest.mark.parametrize("kind", ["geojson", "csv", "yaml"])
def test_show_takes_a_shoreline_a_csv_grid_or_a_scenario_file(tmp_path, capsys, kind):
    (tmp_path / "lake.geojson").write_text(YPACARAI_SHORELINE.read_text())
    (tmp_path / "lake.csv").write_text("0,1,1\n1,1,1\n1,1,0\n")
    (tmp_path / "lake.yaml").write_text("name: from-yaml\nshoreline: lake.geojson\n")
    out = tmp_path / f"{kind}.png"
    assert main(["map", "show", str(tmp_path / f"lake.{kind}"), "--out", str(out)]) == 0
    assert out.read_bytes().startswith(PNG_MAGIC)
    name = {"geojson": "lake", "csv": "lake", "yaml": "from-yaml"}[kind]
    assert f"scenario    {name}" in capsys.readouterr().out


def bad_input(argv, capsys) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("asv-agent: error: ")
    return lines[0]


def test_a_ragged_csv_exits_2_naming_the_file_and_line(tmp_path, capsys):
    path = tmp_path / "ragged.csv"
    path.write_text("0,1,1\n1,1\n")
    message = bad_input(["map", "show", str(path)], capsys)
    assert str(path) in message and "line 2" in message


def test_a_scenario_that_does_not_exist_exits_2(capsys):
    message = bad_input(["map", "show", "lake-titicaca"], capsys)
    assert "lake-titicaca" in message and "ypacarai-homogeneous" in message


def test_a_png_in_a_missing_folder_exits_2(tmp_path, capsys):
    out = tmp_path / "no" / "such" / "map.png"
    message = bad_input(["map", "show", "ypacarai-homogeneous", "--out", str(out)], capsys)
    assert "does not exist" in message and "scenario" not in capsys.readouterr().out


def test_bad_yaml_exits_2_from_a_fresh_interpreter(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("shoreline: lake.geojson\ncell_size_m: big\n")
    result = subprocess.run(
        [sys.executable, "-m", "asv_agent", "map", "show", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    expected = f"asv-agent: error: {path}: cell_size_m: must be a number, not 'big'"
    assert result.stderr.strip() == expected


def test_the_lake_loads_and_map_show_fails_cleanly_without_matplotlib(tmp_path):
    out = str(tmp_path / "m.png")
    script = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from asv_agent.lake import load_scenario\n"
        "assert load_scenario('ypacarai-homogeneous').grid.n_visitable > 0\n"
        "from asv_agent.cli.main import main\n"
        f"sys.exit(main(['map', 'show', 'ypacarai-homogeneous', '--out', {out!r}]))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 1
    assert "25 rows × 19 columns" in result.stdout
    assert "needs matplotlib" in result.stderr and "Traceback" not in result.stderr
