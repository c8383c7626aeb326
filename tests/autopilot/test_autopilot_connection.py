"""Connection URLs are checked before MAVSDK sees them; options refuse nonsense."""

from __future__ import annotations

import pytest

from asv_agent.autopilot.connection import LinkOptions, validate_connection_url
from asv_agent.errors import InputError


@pytest.mark.parametrize(
    "url",
    [
        "serial:///dev/ttyACM0:57600",
        "serial:///dev/ttyUSB0",
        "serial_flowcontrol:///dev/ttyAMA0:921600",
        "udpin://127.0.0.1:14550",
        "udpin://0.0.0.0:14540",
        "udpout://192.168.1.10:14550",
        "tcpout://127.0.0.1:5760",
    ],
)
def test_urls_that_mavsdk_takes_pass(url):
    assert validate_connection_url(url) == url


@pytest.mark.parametrize(
    ("url", "problem"),
    [
        ("/dev/ttyACM0", "not a MAVSDK URL"),
        ("udp://:14540", "not a MAVSDK URL"),
        ("udpin://127.0.0.1", "HOST:PORT"),
        ("udpin://127.0.0.1:0", "port"),
        ("udpin://127.0.0.1:70000", "port"),
        ("serial://ttyACM0:57600", "serial device"),
        ("serial:///dev/ttyACM0:fast", "baud rate"),
    ],
)
def test_bad_urls_name_the_source_the_field_and_the_problem(url, problem):
    with pytest.raises(InputError) as caught:
        validate_connection_url(url, source="boat.yaml", field="autopilot.url")
    assert caught.value.message.startswith("boat.yaml: autopilot.url: ")
    assert problem in caught.value.message


def test_serial_links_reopen_and_network_links_only_when_asked():
    assert LinkOptions().reopens("serial:///dev/ttyACM0:57600")
    assert not LinkOptions().reopens("udpin://127.0.0.1:14550")
    assert LinkOptions(reopen_network_links=True).reopens("udpin://127.0.0.1:14550")
    assert not LinkOptions(reopen_after_s=None).reopens("serial:///dev/ttyACM0:57600")


@pytest.mark.parametrize(
    "bad", [{"component": "drone"}, {"link_timeout_s": 0.0}, {"reopen_after_s": -1.0}]
)
def test_options_refuse_nonsense(bad):
    with pytest.raises(ValueError):
        LinkOptions(**bad)
