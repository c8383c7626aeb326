"""Fault plans from YAML: every field read, every mistake named with its file and field."""

from __future__ import annotations

import pytest

from asv_agent.errors import InputError
from asv_agent.sim.faults import (
    FaultConfig,
    GpsJump,
    NoGoCircle,
    NoGoPolygon,
    OperatorModeChange,
    Window,
    load_faults,
)
from asv_agent.sim.modes import Mode

FULL_PLAN = """
clock: wall
seed: 7
rejection_probability: 0.25
upload_timeout_probability: 0.1
rejected_cells: [[3, 4], [10, 12]]
no_go_zones:
  - circle: {lat: -25.30, lon: -57.35, radius_m: 200}
  - polygon: [[-25.30, -57.36], [-25.31, -57.36], [-25.31, -57.35]]
link_drops: [{start_s: 30, duration_s: 5}]
gps_loss: [{start_s: 60, duration_s: 10}]
gps_jumps: [{at_s: 90, offset_m: [50, -20], duration_s: 4}]
reboot_at_s: 120
operator_modes: [{at_s: 200, mode: manual}]
"""


def write(tmp_path, text: str):
    path = tmp_path / "faults.yaml"
    path.write_text(text)
    return path


def test_every_field_of_a_fault_file_is_read(tmp_path):
    faults = load_faults(write(tmp_path, FULL_PLAN))
    assert faults == FaultConfig(
        clock="wall",
        seed=7,
        rejection_probability=0.25,
        upload_timeout_probability=0.1,
        rejected_cells=((3, 4), (10, 12)),
        no_go_zones=(
            NoGoCircle(-25.30, -57.35, 200.0),
            NoGoPolygon(((-25.30, -57.36), (-25.31, -57.36), (-25.31, -57.35))),
        ),
        link_drops=(Window(30.0, 5.0),),
        gps_loss=(Window(60.0, 10.0),),
        gps_jumps=(GpsJump(90.0, 50.0, -20.0, 4.0),),
        reboots_at_s=(120.0,),
        operator_modes=(OperatorModeChange(200.0, Mode.MANUAL),),
    )


def test_empty_fault_file_is_a_healthy_vehicle(tmp_path):
    assert load_faults(write(tmp_path, "")) == FaultConfig()


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        ("rejection_probability: 1.5", "rejection_probability", "within"),
        ("rejection_probabilty: 0.5", "rejection_probabilty", "unknown field"),
        ("clock: lunar", "clock", "one of"),
        ("link_drops: [{start_s: 3}]", "link_drops[0].duration_s", "missing"),
        ("link_drops: {start_s: 3}", "link_drops", "list"),
        ("gps_jumps: [{at_s: 1, offset_m: [1]}]", "gps_jumps[0].offset_m", "two numbers"),
        ("rejected_cells: [[1, -2]]", "rejected_cells[0][1]", "≥ 0"),
        ("rejected_cells: [[1, 2.5]]", "rejected_cells[0][1]", "integer"),
        (
            "no_go_zones: [{circle: {lat: 95, lon: 0, radius_m: 1}}]",
            "no_go_zones[0].circle.lat",
            "",
        ),
        ("no_go_zones: [{polygon: [[0, 0], [1, 1]]}]", "no_go_zones[0].polygon", "3"),
        (
            "no_go_zones: [{polygon: [[0, 0], [1, 1], [0, 1], [1, 0]]}]",
            "no_go_zones[0].polygon",
            "cross",
        ),
        ("operator_modes: [{at_s: 1, mode: LOITER}]", "operator_modes[0].mode", "unknown mode"),
        ("seed: true", "seed", "integer"),
    ],
)
def test_bad_field_is_named_with_the_file(tmp_path, text, field, problem):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as error:
        load_faults(path)
    assert error.value.source == str(path)
    assert error.value.field == field
    assert problem in error.value.problem


def test_file_that_is_not_yaml_or_not_a_mapping_is_refused(tmp_path):
    for text in ("rejection_probability: [", "- 1\n- 2\n"):
        with pytest.raises(InputError) as error:
            load_faults(write(tmp_path, text))
        assert str(tmp_path / "faults.yaml") in error.value.message


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_faults(tmp_path / "absent.yaml")


def test_windows_and_zones_contain_what_they_say():
    assert Window(10, 5).contains(10) and not Window(10, 5).contains(15)
    faults = FaultConfig(
        no_go_zones=(NoGoPolygon(((-25.30, -57.36), (-25.31, -57.36), (-25.31, -57.35))),)
    )
    assert faults.in_no_go_zone(-25.308, -57.358)
    assert not faults.in_no_go_zone(-25.301, -57.351)  # the triangle's other half
