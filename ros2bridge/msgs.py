"""The ROS 2 messages the bridge speaks, as DDS types named and laid out as ROS 2 generates them.

Written once from the ``.msg`` definitions of ROS 2's ``common_interfaces`` and
``builtin_interfaces`` (Humble and Jazzy have the same fields for these): each ``.msg`` field,
in its order, becomes a struct member of the matching IDL type, named with a trailing
underscore, in the module ``<package>::msg::dds_`` under the name ``<Type>_``, as
``rosidl_generator_dds_idl`` writes the DDS IDL and as ``rmw_cyclonedds_cpp`` names the
types on the wire (``sensor_msgs::msg::dds_::JointState_``). The structs are final
(plain CDR, XCDR1, the encoding ROS 2 uses); ``byte`` is an octet, ``float64`` a double.
Only the member order and types reach the wire; the names are there for the type
information and for readability.
"""


from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import byte, float64, int32, uint32

if TYPE_CHECKING:  # what a sample holds; Cyclone DDS reads the IDL sequence below
    seq = list
else:
    from cyclonedds.idl.types import sequence as seq


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """builtin_interfaces/Time: ``int32 sec``, ``uint32 nanosec``."""

    sec_: int32 = 0
    nanosec_: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """std_msgs/Header: ``builtin_interfaces/Time stamp``, ``string frame_id``."""

    stamp_: Time = field(default_factory=Time)
    frame_id_: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    """std_msgs/String: ``string data``."""

    data_: str = ""


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """sensor_msgs/JointState: ``std_msgs/Header header``, ``string[] name``,
    ``float64[] position``, ``float64[] velocity``, ``float64[] effort``."""

    header_: Header = field(default_factory=Header)
    name_: seq[str] = field(default_factory=list)
    position_: seq[float64] = field(default_factory=list)
    velocity_: seq[float64] = field(default_factory=list)
    effort_: seq[float64] = field(default_factory=list)


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    """geometry_msgs/Vector3: ``float64 x``, ``float64 y``, ``float64 z``."""

    x_: float64 = 0.0
    y_: float64 = 0.0
    z_: float64 = 0.0


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    """geometry_msgs/Wrench: ``Vector3 force``, ``Vector3 torque``."""

    force_: Vector3 = field(default_factory=Vector3)
    torque_: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    """geometry_msgs/WrenchStamped: ``std_msgs/Header header``, ``Wrench wrench``."""

    header_: Header = field(default_factory=Header)
    wrench_: Wrench = field(default_factory=Wrench)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    """diagnostic_msgs/KeyValue: ``string key``, ``string value``."""

    key_: str = ""
    value_: str = ""


#: diagnostic_msgs/DiagnosticStatus's levels (its ``byte`` constants).
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    """diagnostic_msgs/DiagnosticStatus: ``byte level``, ``string name``, ``string message``,
    ``string hardware_id``, ``KeyValue[] values``."""

    level_: byte = OK
    name_: str = ""
    message_: str = ""
    hardware_id_: str = ""
    values_: seq[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    """diagnostic_msgs/DiagnosticArray: ``std_msgs/Header header``,
    ``DiagnosticStatus[] status``."""

    header_: Header = field(default_factory=Header)
    status_: seq[DiagnosticStatus] = field(default_factory=list)


def stamp(seconds: float) -> Time:
    """A builtin_interfaces/Time of ``seconds`` since the epoch (``time.time()``)."""
    sec = int(seconds // 1)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return Time(sec, nanosec)
