"""ROS 2's conventions on plain DDS: topic names, QoS profiles, the domain id, the loopback config.

A ROS 2 topic ``/a/b`` is the DDS topic ``rt/a/b``; a node's publishers and subscriptions
take ``rclpy``'s default QoS (reliable, volatile, keep last 10) unless they stream sensor
data, which ROS 2 sends with its ``SensorDataQoS`` (best effort, volatile, keep last 5);
``robot_state_publisher`` latches ``robot_description`` (reliable, transient local, keep
last 1), and so do we. Samples are plain CDR (XCDR1), which is what ``rmw_cyclonedds_cpp``
writes and reads. The domain is ``ROS_DOMAIN_ID`` (0 when unset); Cyclone DDS itself reads
``CYCLONEDDS_URI`` for its configuration, as under ROS 2.

:func:`loopback_config` is the configuration the tests and the benchmark run under: the
``lo`` interface only, multicast off, 127.0.0.1 the only peer.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from ros2bridge.errors import BridgeError

#: What a ROS 2 domain id may be (DDS allows up to 232; ROS 2 documents 0-101 on Linux).
MAX_DOMAIN_ID = 232


def require_cyclonedds() -> None:
    """BridgeError (saying how to install it) unless Cyclone DDS's Python binding imports."""
    try:
        import cyclonedds.domain  # noqa: F401
    except ImportError as err:
        raise BridgeError(f"the ROS 2 bridge needs Eclipse Cyclone DDS's Python binding "
                          f"({err}): pip install rh8d-sdk[ros2]") from None


def dds_topic(ros_name: str) -> str:
    """The DDS topic of a ROS 2 topic name: ``/rh8d/joint_states`` -> ``rt/rh8d/joint_states``."""
    if not ros_name.startswith("/") or ros_name.endswith("/") or "//" in ros_name:
        raise ValueError(f"a fully qualified ROS 2 topic name is /a/b, got {ros_name!r}")
    return "rt" + ros_name


def domain_id(environ: Mapping[str, str] | None = None) -> int:
    """``ROS_DOMAIN_ID`` (0 when unset or empty); BridgeError when it is not a domain id."""
    text = (os.environ if environ is None else environ).get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise BridgeError(f"ROS_DOMAIN_ID must be a whole number from 0 to {MAX_DOMAIN_ID}, "
                          f"got {text!r}")
    return value


def qos_profiles() -> dict[str, Any]:
    """Cyclone DDS Qos objects for ROS 2's profiles: ``default``, ``sensor_data``, ``latched``.

    Every one asks for XCDR1 (plain CDR) only, the representation ROS 2 uses.
    """
    from cyclonedds.core import Policy
    from cyclonedds.qos import Qos
    from cyclonedds.util import duration

    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    return {
        "default": Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
                       Policy.Durability.Volatile, Policy.History.KeepLast(10), xcdr1),
        "sensor_data": Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                           Policy.History.KeepLast(5), xcdr1),
        "latched": Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
                       Policy.Durability.TransientLocal, Policy.History.KeepLast(1), xcdr1),
    }


def loopback_config(*, trace_file: str | None = None) -> str:
    """A Cyclone DDS configuration (XML) on the loopback interface alone: multicast off,
    127.0.0.1 the only discovery peer, participant indices assigned so that unicast
    discovery finds every participant on this machine. ``trace_file``: also log the
    configuration and discovery there (what a test reads to check the addresses)."""
    tracing = "" if trace_file is None else (
        "<Tracing><Verbosity>config</Verbosity><Category>config,discovery</Category>"
        f"<OutputFile>{trace_file}</OutputFile></Tracing>")
    return (
        '<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">'
        '<General><Interfaces><NetworkInterface name="lo" multicast="false"/></Interfaces>'
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
        '<Peers><Peer Address="127.0.0.1"/></Peers></Discovery>'
        f"{tracing}</Domain></CycloneDDS>")
