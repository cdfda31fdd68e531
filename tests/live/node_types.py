"""ROS 2 types `pushdrag node` speaks, declared for Eclipse Cyclone DDS's Python binding as IDL
structs with ROS 2's DDS names (Humble's layouts; the MarkerArray's is also Iron's and Jazzy's):
the node's outputs (std_msgs/String, nav_msgs/Path, visualization_msgs/MarkerArray,
diagnostic_msgs/DiagnosticArray, rcl_interfaces/Log, rcl_interfaces/ParameterEvent,
rmw_dds_common's graph entry) and the parameter services' requests and replies, each after the
request header rmw_cyclonedds puts first (client id, sequence). The camera's and TF's base
types are the peer's (peer.py)."""

from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import (array, float32, float64, int32, int64, sequence, uint8,
                                  uint32, uint64)

# The camera's and TF's base types, as the peer declares them.
from peer import CompressedImage, Header, Point, Pose, Quaternion, Time, Vector3  # noqa: F401


@final
@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@final
@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@final
@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@final
@dataclass
class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    header: Header
    poses: sequence[PoseStamped]


@final
@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32
    g: float32
    b: float32
    a: float32


@final
@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32
    v: float32


@final
@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str
    data: sequence[uint8]


@final
@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header
    ns: str
    id: int32
    type: int32
    action: int32
    pose: Pose
    scale: Vector3
    color: ColorRGBA
    lifetime: Duration
    frame_locked: bool
    points: sequence[Point]
    colors: sequence[ColorRGBA]
    texture_resource: str
    texture: CompressedImage
    uv_coordinates: sequence[UVCoordinate]
    text: str
    mesh_resource: str
    mesh_file: MeshFile
    mesh_use_embedded_materials: bool


@final
@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker]


@final
@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@final
@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@final
@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header
    status: sequence[DiagnosticStatus]


@final
@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time
    level: uint8
    name: str
    msg: str
    file: str
    function: str
    line: uint32


@final
@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@final
@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@final
@dataclass
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    stamp: Time
    node: str
    new_parameters: sequence[Parameter]
    changed_parameters: sequence[Parameter]
    deleted_parameters: sequence[Parameter]


@final
@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@final
@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64
    to_value: float64
    step: float64


@final
@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64
    to_value: int64
    step: uint64


@final
@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str
    type: uint8
    description: str
    additional_constraints: str
    read_only: bool
    dynamic_typing: bool
    floating_point_range: sequence[FloatingPointRange, 1]
    integer_range: sequence[IntegerRange, 1]


@final
@dataclass
class GetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    client: uint64
    sequence_number: int64
    names: sequence[str]


@final
@dataclass
class GetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    client: uint64
    sequence_number: int64
    values: sequence[ParameterValue]


@final
@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    client: uint64
    sequence_number: int64
    parameters: sequence[Parameter]


@final
@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    client: uint64
    sequence_number: int64
    results: sequence[SetParametersResult]


@final
@dataclass
class SetParametersAtomicallyRequest(
        IdlStruct, typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Request_"):
    client: uint64
    sequence_number: int64
    parameters: sequence[Parameter]


@final
@dataclass
class SetParametersAtomicallyResponse(
        IdlStruct, typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Response_"):
    client: uint64
    sequence_number: int64
    result: SetParametersResult


@final
@dataclass
class DescribeParametersRequest(
        IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Request_"):
    client: uint64
    sequence_number: int64
    names: sequence[str]


@final
@dataclass
class DescribeParametersResponse(
        IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Response_"):
    client: uint64
    sequence_number: int64
    descriptors: sequence[ParameterDescriptor]


@final
@dataclass
class ListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    client: uint64
    sequence_number: int64
    prefixes: sequence[str]
    depth: uint64


@final
@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str]
    prefixes: sequence[str]


@final
@dataclass
class ListParametersResponse(
        IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    client: uint64
    sequence_number: int64
    result: ListParametersResult


@final
@dataclass
class GetParameterTypesRequest(
        IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Request_"):
    client: uint64
    sequence_number: int64
    names: sequence[str]


@final
@dataclass
class GetParameterTypesResponse(
        IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Response_"):
    client: uint64
    sequence_number: int64
    types: sequence[uint8]


@final
@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 24]


@final
@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str
    node_name: str
    reader_gid_seq: sequence[Gid]
    writer_gid_seq: sequence[Gid]


@final
@dataclass
class ParticipantEntitiesInfo(
        IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: Gid
    node_entities_info_seq: sequence[NodeEntitiesInfo]


# Each service: its request type and reply type.
SERVICES = {
    "get_parameters": (GetParametersRequest, GetParametersResponse),
    "set_parameters": (SetParametersRequest, SetParametersResponse),
    "set_parameters_atomically": (SetParametersAtomicallyRequest, SetParametersAtomicallyResponse),
    "describe_parameters": (DescribeParametersRequest, DescribeParametersResponse),
    "list_parameters": (ListParametersRequest, ListParametersResponse),
    "get_parameter_types": (GetParameterTypesRequest, GetParameterTypesResponse),
}
