"""Stamps on a boat computer that may have no clock."""

from asv_agent.mission.clock import CLOCK_SET_AFTER_UNIX_S, MissionClock

GOOD = CLOCK_SET_AFTER_UNIX_S + 1e6


def clock(system, synchronised, gps=None):
    return MissionClock(
        gps_unix_s_at=lambda now: gps,
        system_unix_s=lambda: system,
        monotonic_s=lambda: 100.0,
        synchronised=lambda: synchronised,
    )


def test_a_synchronised_system_clock_wins():
    assert clock(GOOD, True, gps=GOOD + 50).stamp().source == "system"


def test_gps_time_is_used_while_the_system_clock_is_not_synchronised():
    stamp = clock(GOOD, False, gps=GOOD + 50).stamp()
    assert (stamp.source, stamp.unix_s) == ("gps", GOOD + 50)


def test_a_clock_from_1970_is_never_used():
    assert clock(0.0, None, gps=GOOD).stamp().source == "gps"
    stamp = clock(0.0, None, gps=None).stamp()
    assert (stamp.source, stamp.unix_s) == ("none", None)


def test_without_gps_an_unsynchronised_plausible_clock_is_used_and_said_so():
    assert clock(GOOD, False).stamp().source == "system-unsynchronised"


def test_unknown_synchronisation_trusts_a_plausible_clock():
    assert clock(GOOD, None, gps=GOOD + 9).stamp().source == "system"
