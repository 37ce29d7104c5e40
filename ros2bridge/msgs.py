"""The ROS 2 messages the bridge speaks: DDS types named and laid out as ROS 2 has them on the wire.

Written once from the ``.msg`` definitions of ROS 2's ``common_interfaces`` and
``builtin_interfaces`` (Humble and Jazzy have the same fields for these): each ``.msg``
field, in its order, becomes a struct member of the matching IDL type, in a struct named
``<package>::msg::dds_::<Type>_`` (``sensor_msgs::msg::dds_::JointState_``), the name
``rmw_cyclonedds_cpp`` gives the type on the wire. The structs are final: plain CDR
(XCDR1), what ROS 2 writes; ``float64`` is a double, ``byte`` one unsigned byte.

Only the type name, the member order and the members' types reach the wire. Humble's and
Jazzy's ``rmw_cyclonedds_cpp`` register no type information, so endpoints match on the type
name alone. Members are named as the ``.msg`` fields (as in ROS 2's introspection type
support, from which newer ``rmw_cyclonedds_cpp`` sources build their dynamic types), not
with the trailing underscore of ``rosidl_generator_dds_idl``'s IDL.
"""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, uint8, uint32

if TYPE_CHECKING:  # what a sample holds; Cyclone DDS reads the IDL sequence below
    seq = list
else:
    from cyclonedds.idl.types import sequence as seq


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """builtin_interfaces/Time: ``int32 sec``, ``uint32 nanosec``."""

    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """std_msgs/Header: ``builtin_interfaces/Time stamp``, ``string frame_id``."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    """std_msgs/String: ``string data``."""

    data: str = ""


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """sensor_msgs/JointState: ``std_msgs/Header header``, ``string[] name``,
    ``float64[] position``, ``float64[] velocity``, ``float64[] effort``."""

    header: Header = field(default_factory=Header)
    name: seq[str] = field(default_factory=list)
    position: seq[float64] = field(default_factory=list)
    velocity: seq[float64] = field(default_factory=list)
    effort: seq[float64] = field(default_factory=list)


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    """geometry_msgs/Vector3: ``float64 x``, ``float64 y``, ``float64 z``."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    """geometry_msgs/Wrench: ``Vector3 force``, ``Vector3 torque``."""

    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    """geometry_msgs/WrenchStamped: ``std_msgs/Header header``, ``Wrench wrench``."""

    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    """diagnostic_msgs/KeyValue: ``string key``, ``string value``."""

    key: str = ""
    value: str = ""


#: diagnostic_msgs/DiagnosticStatus's levels (its ``byte`` constants).
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    """diagnostic_msgs/DiagnosticStatus: ``byte level``, ``string name``, ``string message``,
    ``string hardware_id``, ``KeyValue[] values``."""

    level: uint8 = OK
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: seq[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    """diagnostic_msgs/DiagnosticArray: ``std_msgs/Header header``,
    ``DiagnosticStatus[] status``."""

    header: Header = field(default_factory=Header)
    status: seq[DiagnosticStatus] = field(default_factory=list)


def stamp(seconds: float) -> Time:
    """A builtin_interfaces/Time of ``seconds`` since the epoch (``time.time()``)."""
    sec = int(seconds // 1)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return Time(sec, nanosec)
