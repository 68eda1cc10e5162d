"""The project's Fast DDS profile: when it applies, and that Fast DDS loads it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from grasp_common.dds_profile import (
    LOCALHOST_PROFILE,
    PROFILE,
    PROFILES_ENV,
    RANGE_ENV,
    use_project_profile,
)

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_it_applies_on_a_plain_environment(tmp_path: Path) -> None:
    env: dict[str, str] = {}
    assert use_project_profile(env, cwd=tmp_path)
    assert env == {PROFILES_ENV: str(PROFILE)}
    assert PROFILE.is_file()


@pytest.mark.parametrize("value", ["LOCALHOST", "localhost"])
def test_localhost_gets_the_udp_localhost_profile_and_system_default(
    tmp_path: Path, value: str
) -> None:
    env = {RANGE_ENV: value}
    assert use_project_profile(env, cwd=tmp_path)
    assert env == {PROFILES_ENV: str(LOCALHOST_PROFILE), RANGE_ENV: "SYSTEM_DEFAULT"}
    assert LOCALHOST_PROFILE.is_file()


@pytest.mark.parametrize(
    "env",
    [
        {RANGE_ENV: "SUBNET"},
        {RANGE_ENV: "LOCALHOST", "ROS_STATIC_PEERS": "192.168.1.7"},
    ],
)
def test_other_ranges_keep_theirs_with_the_udp_profile(tmp_path: Path, env: dict[str, str]) -> None:
    before = dict(env)
    assert use_project_profile(env, cwd=tmp_path)
    assert env == {**before, PROFILES_ENV: str(PROFILE)}


def test_a_childs_inherited_choice_is_kept_or_remade() -> None:
    child = {PROFILES_ENV: str(LOCALHOST_PROFILE), RANGE_ENV: "SYSTEM_DEFAULT"}
    assert use_project_profile(child)
    assert child == {PROFILES_ENV: str(LOCALHOST_PROFILE), RANGE_ENV: "SYSTEM_DEFAULT"}
    # a child told LOCALHOST again (a test's environment) gets the conversion again
    again = {PROFILES_ENV: str(LOCALHOST_PROFILE), RANGE_ENV: "LOCALHOST"}
    assert use_project_profile(again)
    assert again == child
    subnet = {PROFILES_ENV: str(LOCALHOST_PROFILE), RANGE_ENV: "SUBNET"}
    assert use_project_profile(subnet)
    assert subnet == {PROFILES_ENV: str(PROFILE), RANGE_ENV: "SUBNET"}


def _participant(path: Path) -> ET.Element:
    participants = ET.parse(path).getroot().findall("f:participant", NS)
    assert len(participants) == 1 and participants[0].get("is_default_profile") == "true"
    return participants[0]


@pytest.mark.parametrize("path", [PROFILE, LOCALHOST_PROFILE])
def test_both_profiles_use_udp_alone(path: Path) -> None:
    rtps = _participant(path).find("f:rtps", NS)
    assert rtps.findtext("f:useBuiltinTransports", namespaces=NS) == "false"
    ids = [e.text for e in rtps.findall("f:userTransports/f:transport_id", NS)]
    kinds = {
        d.findtext("f:transport_id", namespaces=NS): d.findtext("f:type", namespaces=NS)
        for d in ET.parse(path)
        .getroot()
        .findall("f:transport_descriptors/f:transport_descriptor", NS)
    }
    assert ids and all(kinds[i] == "UDPv4" for i in ids)


def test_the_localhost_profile_stays_on_the_loopback_interface() -> None:
    root = ET.parse(LOCALHOST_PROFILE).getroot()
    descriptor = root.find("f:transport_descriptors/f:transport_descriptor", NS)
    assert [a.text for a in descriptor.findall("f:interfaceWhiteList/f:address", NS)] == [
        "127.0.0.1"
    ]
    builtin = _participant(LOCALHOST_PROFILE).find("f:rtps/f:builtin", NS)
    for where in ("f:metatrafficUnicastLocatorList", "f:initialPeersList"):
        assert [a.text for a in builtin.findall(f"{where}/f:locator/f:udpv4/f:address", NS)] == [
            "127.0.0.1"
        ]
    assert builtin.find("f:metatrafficMulticastLocatorList", NS) is None


@pytest.mark.parametrize(
    "env",
    [
        {"FASTRTPS_DEFAULT_PROFILES_FILE": "/elsewhere/mine.xml"},
        {"FASTDDS_DEFAULT_PROFILES_FILE": "/elsewhere/mine.xml"},
        {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
        {"GRASP_FASTDDS_PROFILE": "0"},
        {"GRASP_FASTDDS_PROFILE": "off"},
    ],
)
def test_the_users_configuration_wins(tmp_path: Path, env: dict[str, str]) -> None:
    before = dict(env)
    assert not use_project_profile(env, cwd=tmp_path)
    assert env == before


def test_a_default_profiles_file_in_the_working_directory_wins(tmp_path: Path) -> None:
    (tmp_path / "DEFAULT_FASTRTPS_PROFILES.xml").write_text("<profiles/>")
    env: dict[str, str] = {}
    assert not use_project_profile(env, cwd=tmp_path)
    assert env == {}


@pytest.mark.parametrize("path", [PROFILE, LOCALHOST_PROFILE])
def test_the_profiles_set_the_announcements_they_document(path: Path) -> None:
    disc = _participant(path).find("f:rtps/f:builtin/f:discovery_config", NS)
    assert disc.findtext("f:leaseAnnouncement/f:sec", namespaces=NS) == "1"
    assert disc.findtext("f:initialAnnouncements/f:count", namespaces=NS) == "10"
    assert disc.findtext("f:initialAnnouncements/f:period/f:nanosec", namespaces=NS) == "200000000"
