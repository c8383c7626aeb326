"""MavsdkLink against the simulated autopilot over loopback UDP: telemetry, uploads, modes."""

from __future__ import annotations

import asyncio
import contextlib
import math
from concurrent.futures import ThreadPoolExecutor

import pytest
from structlog.testing import capture_logs

from asv_agent.autopilot import (
    AutopilotKind,
    FlightMode,
    GpsFix,
    LinkError,
    LinkOptions,
    ReachSource,
)
from asv_agent.autopilot.mavsdk_link import MavsdkLink
from asv_agent.autopilot.waypoint import MAV_CMD_NAV_LOITER_TIME
from asv_agent.errors import InputError
from asv_agent.geodesy import distance_m
from asv_agent.sim import FaultConfig, Flavour, Mode
from asv_agent.sim.faults import Window
from asv_agent.sim.geo import LocalFrame
from asv_agent.sim.water_field import SENSOR_NAMES

# Generous bounds that only stop a broken test from hanging; nothing is timed against them.
HANG_GUARD_S = 30.0
# MISSION_ITEM_REACHED and the mission progress reach MAVSDK through different plugins, so
# either may arrive first; both are the vehicle's word, unlike our GPS-distance fallback.
VEHICLE_REPORTED = {ReachSource.MISSION_ITEM_REACHED, ReachSource.MISSION_PROGRESS}


def offset_deg(origin: tuple[float, float], east_m: float, north_m: float) -> tuple[float, float]:
    return LocalFrame(*origin).to_geodetic(east_m, north_m)


async def test_telemetry_reports_the_boats_position_mode_arming_fix_battery_and_time(
    boat_and_link,
):
    sim, link = boat_and_link
    t = await link.wait_telemetry(
        lambda t: (
            t.has_position_fix
            and t.battery_remaining_pct is not None
            and t.home_lat_deg is not None
            and t.unix_time_us is not None
            and t.hdop is not None
        ),
        timeout_s=HANG_GUARD_S,
    )
    assert t is not None
    assert link.autopilot is AutopilotKind.ARDUPILOT
    assert t.connected
    assert distance_m(t.lat_deg, t.lon_deg, *sim.position_deg) < 1.0
    assert distance_m(t.home_lat_deg, t.home_lon_deg, *sim.vehicle.home_deg) < 1.0
    assert t.flight_mode is FlightMode.HOLD and t.flight_mode_raw == "HOLD"
    assert t.armed is sim.armed is True
    assert t.fix_type >= GpsFix.FIX_3D and t.satellites > 0
    assert t.battery_remaining_pct == pytest.approx(100 * sim.vehicle.battery_remaining, abs=1)
    sim_unix_s = sim.config.epoch_unix_s + sim.sim_time_s
    assert t.unix_time_s_at(t.unix_time_monotonic_s) == pytest.approx(sim_unix_s, abs=60)


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4])
async def test_an_accepted_upload_is_set_current_and_reached_where_it_was_sent(
    start_boat, connect, flavour
):
    sim, url = await start_boat(autopilot=flavour)
    link = await connect(url)
    target = offset_deg(sim.position_deg, east_m=30.0, north_m=20.0)

    result = await link.upload_waypoint(*target, timeout_s=5.0)

    assert result.accepted and result.reason == "ACCEPTED"
    items = sim.mission_items
    waypoint = items[result.waypoint_seq]
    assert (waypoint.lat_deg, waypoint.lon_deg) == pytest.approx(target, abs=1e-7)
    if flavour is Flavour.ARDUPILOT:  # item 0 is home; the waypoint comes after it
        assert result.waypoint_seq == 1 and len(items) == 2
    else:
        assert result.waypoint_seq == 0 and len(items) == 1
    assert sim.current_seq == result.waypoint_seq

    assert (await link.start_mission()).accepted
    reached = await link.wait_reached(result.final_seq, timeout_s=HANG_GUARD_S)

    assert reached is not None and reached.seq == result.final_seq
    assert reached.source in VEHICLE_REPORTED
    assert result.final_seq in sim.reached_seqs
    assert distance_m(*sim.position_deg, *target) < 10.0


async def test_reaching_item_1_of_the_last_mission_does_not_count_for_the_next_upload(
    boat_and_link,
):
    sim, link = boat_and_link
    first = await link.upload_waypoint(*offset_deg(sim.position_deg, east_m=15.0, north_m=0.0))
    assert (await link.start_mission()).accepted
    assert await link.wait_reached(first.final_seq, HANG_GUARD_S) is not None

    second_target = offset_deg(sim.position_deg, east_m=0.0, north_m=40.0)
    second = await link.upload_waypoint(*second_target)

    assert second.accepted and second.final_seq == first.final_seq  # both are item 1
    assert await link.wait_reached(second.final_seq, timeout_s=0) is None
    reached = await link.wait_reached(second.final_seq, HANG_GUARD_S)
    assert reached is not None and reached.source in VEHICLE_REPORTED
    assert distance_m(*sim.position_deg, *second_target) < 10.0


async def test_a_loiter_is_uploaded_after_the_waypoint_and_reported_in_the_event_stream(
    boat_and_link,
):
    sim, link = boat_and_link
    target = offset_deg(sim.position_deg, east_m=-25.0, north_m=0.0)
    result = await link.upload_waypoint(*target, loiter_s=4.0)
    assert result.accepted and result.final_seq == result.waypoint_seq + 1
    loiter = sim.mission_items[result.final_seq]
    assert loiter.command == MAV_CMD_NAV_LOITER_TIME and loiter.param1 == 4.0

    seen: list[int] = []
    async with contextlib.aclosing(link.reached_events()) as events:
        assert (await link.start_mission()).accepted
        async with asyncio.timeout(HANG_GUARD_S):
            async for event in events:
                seen.append(event.seq)
                if event.seq == result.final_seq:
                    break
    assert seen == [result.waypoint_seq, result.final_seq]
    assert sim.reached_seqs[-2:] == seen


async def test_a_denied_upload_comes_back_as_a_typed_rejection(start_boat, connect):
    sim, url = await start_boat(faults=FaultConfig(rejection_probability=1.0))
    link = await connect(url)
    target = offset_deg(sim.position_deg, east_m=10.0, north_m=10.0)

    result = await link.upload_waypoint(*target)

    assert not result.accepted
    assert (result.reason, result.stage) == ("DENIED", "upload")
    assert sim.uploads_rejected == 1 and sim.mission_items == ()


async def test_an_unanswered_upload_comes_back_as_timeout_instead_of_hanging(start_boat, connect):
    sim, url = await start_boat(faults=FaultConfig(upload_timeout_probability=1.0))
    link = await connect(url)
    target = offset_deg(sim.position_deg, east_m=10.0, north_m=10.0)

    async with asyncio.timeout(HANG_GUARD_S):
        result = await link.upload_waypoint(*target, timeout_s=1.0)

    assert not result.accepted
    assert (result.reason, result.stage) == ("TIMEOUT", "upload")
    assert sim.uploads_stalled >= 1 and sim.mission_items == ()


async def test_mode_changes_are_read_back_from_the_heartbeat(boat_and_link):
    sim, link = boat_and_link
    assert (await link.upload_waypoint(*offset_deg(sim.position_deg, 50.0, 0.0))).accepted
    for mode in (FlightMode.AUTO, FlightMode.HOLD, FlightMode.RTL):
        result = await link.set_mode(mode)
        assert result.accepted, result
        seen = await link.wait_telemetry(lambda t, m=mode: t.flight_mode is m, HANG_GUARD_S)
        assert seen is not None and sim.mode is Mode(mode.value)


async def test_auto_without_a_mission_is_refused_by_ardupilot_as_a_typed_result(boat_and_link):
    sim, link = boat_and_link
    result = await link.set_mode("AUTO")
    assert not result.accepted and result.reason != "ACCEPTED"
    assert sim.mode is Mode.HOLD


async def test_modes_the_link_cannot_set_are_refused_without_sending_anything(boat_and_link):
    _, link = boat_and_link
    assert (await link.set_mode("MANUAL")).reason == "UNSUPPORTED_MODE"
    assert (await link.set_mode("TURBO")).reason == "UNSUPPORTED_MODE"


async def test_an_operator_leaving_auto_shows_in_the_flight_mode(boat_and_link):
    sim, link = boat_and_link
    assert (await link.upload_waypoint(*offset_deg(sim.position_deg, 80.0, 0.0))).accepted
    assert (await link.start_mission()).accepted
    assert await link.wait_telemetry(lambda t: t.flight_mode is FlightMode.AUTO, HANG_GUARD_S)

    sim.set_mode_as_operator("MANUAL")

    seen = await link.wait_telemetry(lambda t: t.flight_mode is FlightMode.MANUAL, HANG_GUARD_S)
    assert seen is not None and seen.flight_mode_raw == "MANUAL"


async def test_goto_switches_to_guided_and_is_reached_by_distance(boat_and_link):
    sim, link = boat_and_link
    target = offset_deg(sim.position_deg, east_m=0.0, north_m=-30.0)

    assert (await link.goto(*target)).accepted
    reached = await link.wait_reached(None, HANG_GUARD_S, fallback_distance_m=4.0)

    assert link.telemetry.flight_mode is FlightMode.GUIDED
    assert reached is not None and reached.source is ReachSource.DISTANCE
    assert reached.distance_m <= 4.0
    assert distance_m(*sim.position_deg, *target) < 8.0


async def test_gps_loss_shows_as_no_fix_and_no_position(start_boat, connect):
    no_gps = FaultConfig(clock="wall", gps_loss=(Window(start_s=0.0, duration_s=600.0),))
    _, url = await start_boat(faults=no_gps)
    link = await connect(url)

    t = await link.wait_telemetry(lambda t: t.fix_type is GpsFix.NO_FIX, HANG_GUARD_S)

    assert t is not None and not t.has_position_fix
    assert t.lat_deg is None and t.satellites == 0


async def test_sensor_readings_arrive_as_named_values(boat_and_link):
    _, link = boat_and_link
    readings: dict[str, float] = {}
    async with contextlib.aclosing(link.named_values()) as values, asyncio.timeout(HANG_GUARD_S):
        async for name, value, time_boot_ms in values:
            assert time_boot_ms > 0
            readings[name] = value
            if set(readings) == set(SENSOR_NAMES):
                break
    assert all(math.isfinite(v) for v in readings.values())


async def test_a_link_silent_for_5_s_reads_disconnected_then_comes_back_by_itself(
    start_boat, connect
):
    sim, url = await start_boat(faults=FaultConfig(clock="wall"))
    link = await connect(url)

    sim.drop_link(5.0)

    assert await link.wait_telemetry(lambda t: not t.connected, HANG_GUARD_S)
    assert await link.wait_telemetry(lambda t: t.connected, HANG_GUARD_S)
    assert (await link.upload_waypoint(*offset_deg(sim.position_deg, 10.0, 0.0))).accepted


async def test_a_silent_link_is_reopened_and_works_again(start_boat, connect):
    sim, url = await start_boat(faults=FaultConfig(clock="wall"))
    options = LinkOptions(link_timeout_s=0.3, reopen_after_s=0.6, reopen_network_links=True)
    link = await connect(url, options)

    with capture_logs() as logs:
        sim.drop_link(2.0)
        assert await link.wait_telemetry(lambda t: not t.connected, HANG_GUARD_S)
        assert await link.wait_telemetry(lambda t: t.connected, HANG_GUARD_S)

    assert "autopilot.link_reopened" in [entry["event"] for entry in logs]
    assert (await link.upload_waypoint(*offset_deg(sim.position_deg, 10.0, 0.0))).accepted


async def test_mavsdk_log_lines_go_to_structlog_and_not_to_stderr(start_boat, capfd):
    _, url = await start_boat()
    with capture_logs() as logs:
        async with MavsdkLink() as link:
            await link.connect(url, timeout_s=10.0)

    forwarded = [entry for entry in logs if entry["event"] == "mavsdk.log"]
    assert any("MAVSDK version" in entry["message"] for entry in forwarded)
    assert all({"mavsdk_level", "file", "line", "log_level"} <= set(e) for e in forwarded)
    out, err = capfd.readouterr()
    assert "MAVSDK version" not in err + out


async def test_connecting_where_no_autopilot_answers_raises_link_error(free_port):
    link = MavsdkLink()
    with pytest.raises(LinkError, match="no autopilot heartbeat"):
        await link.connect(f"udpin://127.0.0.1:{free_port}", timeout_s=0.5)
    assert not link.telemetry.connected
    assert (await link.start_mission()).reason == "NOT_CONNECTED"


async def test_a_serial_device_that_does_not_exist_raises_link_error(tmp_path):
    link = MavsdkLink()
    with pytest.raises(LinkError, match="cannot open"):
        await link.connect(f"serial://{tmp_path / 'ttyACM0'}:57600", timeout_s=1.0)
    assert not link.telemetry.connected


async def test_a_bad_url_is_bad_input_and_opens_nothing():
    link = MavsdkLink()
    with pytest.raises(InputError, match="not a MAVSDK URL"):
        await link.connect("udp://:14540")
    await link.close()


async def test_after_close_commands_answer_not_connected_and_streams_end(boat_and_link):
    sim, link = boat_and_link
    values = link.named_values()
    await link.close()

    result = await link.upload_waypoint(*offset_deg(sim.position_deg, 10.0, 0.0))

    assert (result.accepted, result.reason) == (False, "NOT_CONNECTED")
    assert (await link.set_mode("HOLD")).reason == "NOT_CONNECTED"
    assert not link.telemetry.connected
    assert [value async for value in values] == []


async def test_close_waits_for_unanswered_commands_so_no_mavsdk_thread_stays_blocked(
    start_boat, connect
):
    # A MAVSDK destroyed under a blocking call leaves that executor thread blocked for good.
    # With a two-thread executor, two such threads would make the next connect hang.
    loop = asyncio.get_running_loop()
    small = ThreadPoolExecutor(max_workers=2)
    loop.set_default_executor(small)
    try:
        sim, url = await start_boat(faults=FaultConfig(clock="wall"))
        link = await connect(url)
        sim.drop_link(60.0)
        results = [
            await link.set_mode("RTL", timeout_s=0.1),
            await link.start_mission(timeout_s=0.1),
        ]
        await link.close()

        assert [r.reason for r in results] == ["TIMEOUT", "TIMEOUT"]
        _, second_url = await start_boat()
        async with asyncio.timeout(HANG_GUARD_S):
            second = await connect(second_url)
        assert second.telemetry.connected
    finally:
        loop.set_default_executor(ThreadPoolExecutor())
        small.shutdown(wait=False)
