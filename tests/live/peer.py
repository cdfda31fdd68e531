"""An independent ROS 2 publisher for pushdrag's live tests: Eclipse Cyclone DDS (its Python
binding) replays a ROS 2 bag with ROS 2's naming (`rt/` + topic, `pkg::msg::dds_::Type_`)
and QoS (sensor data best effort; /tf reliable; /tf_static reliable + transient local), at
the bag's recorded rate. The message types are declared here as IDL structs; every bag
message is decoded by them and must serialize back to its very bytes before it is sent.

Run only inside the private network namespace of tests/live/netns.sh.
"""

import argparse
import hashlib
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@final
@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header
    height: uint32
    width: uint32
    encoding: str
    is_bigendian: uint8
    step: uint32
    data: sequence[uint8]


@final
@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header
    format: str
    data: sequence[uint8]


@final
@dataclass
class RegionOfInterest(IdlStruct, typename="sensor_msgs::msg::dds_::RegionOfInterest_"):
    x_offset: uint32
    y_offset: uint32
    height: uint32
    width: uint32
    do_rectify: bool


@final
@dataclass
class CameraInfo(IdlStruct, typename="sensor_msgs::msg::dds_::CameraInfo_"):
    header: Header
    height: uint32
    width: uint32
    distortion_model: str
    d: sequence[float64]
    k: array[float64, 9]
    r: array[float64, 9]
    p: array[float64, 12]
    binning_x: uint32
    binning_y: uint32
    roi: RegionOfInterest


@final
@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@final
@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@final
@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@final
@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@final
@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@final
@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@final
@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@final
@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@final
@dataclass
class ObjectHypothesis(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesis_"):
    class_id: str
    score: float64


@final
@dataclass
class ObjectHypothesisWithPose(
    IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesisWithPose_"
):
    hypothesis: ObjectHypothesis
    pose: PoseWithCovariance


@final
@dataclass
class BoundingBox3D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox3D_"):
    center: Pose
    size: Vector3


@final
@dataclass
class Detection3D(IdlStruct, typename="vision_msgs::msg::dds_::Detection3D_"):
    header: Header
    results: sequence[ObjectHypothesisWithPose]
    bbox: BoundingBox3D
    id: str


@final
@dataclass
class Detection3DArray(IdlStruct, typename="vision_msgs::msg::dds_::Detection3DArray_"):
    header: Header
    detections: sequence[Detection3D]


TYPES = {
    "sensor_msgs/msg/Image": Image,
    "sensor_msgs/msg/CompressedImage": CompressedImage,
    "sensor_msgs/msg/CameraInfo": CameraInfo,
    "tf2_msgs/msg/TFMessage": TFMessage,
    "vision_msgs/msg/Detection3DArray": Detection3DArray,
}

RELIABLE = Policy.Reliability.Reliable(duration(seconds=1))
# CDR as ROS 2 sends it (XCDR1).
XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)


def qos_of(topic):
    """The QoS ROS 2 publishes the topic with."""
    if topic == "/tf_static":
        return Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(100), XCDR1)
    if topic == "/tf":
        return Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(100), XCDR1)
    return Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5), XCDR1)


def padded(data):
    """A payload padded to 4 bytes, as Cyclone sends it."""
    return data + b"\0" * (-len(data) % 4)


def checked_sample(kind, raw):
    """The bag message decoded by its IDL type; it must serialize back to its own bytes."""
    sample = kind.deserialize(raw)
    again = sample.serialize(use_version_2=False)
    if padded(again) != padded(raw):
        raise SystemExit(f"peer: the {kind.__name__} IDL does not round-trip a bag message")
    # Send the bag's own bytes, not a re-serialization (the same, checked above), framed as
    # ROS 2's Cyclone DDS (rmw_cyclonedds) and Fast DDS send them: padded to 4 bytes with the
    # padding's count in the encapsulation options (DDS-XTypes 1.3 7.6.3.1.2). The Python
    # binding would pad without saying so, and the reader could not tell the bytes apart.
    framed = framed_payload(raw)
    sample.serialize = lambda **_: framed
    return sample


def framed_payload(raw):
    """The payload padded to 4 bytes, its encapsulation options naming the padding."""
    pad = -len(raw) % 4
    return raw[:2] + bytes([raw[2], (raw[3] & ~0b11) | pad]) + raw[4:] + b"\0" * pad


def wait_matched(writers, names, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if all(len(writers[n].get_matched_subscriptions()) > 0 for n in names):
            return True
        time.sleep(0.05)
    return False


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--bag", required=True)
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--rate", type=float, default=1.0, help="replay speed (1 = recorded)")
    parser.add_argument("--tf-static-first", action="store_true",
                        help="publish /tf_static before any reader joins (a late joiner)")
    parser.add_argument("--hostile", action="store_true",
                        help="between the frames, send malformed messages on the depth topic")
    parser.add_argument("--loop", type=int, default=1,
                        help="replay the bag this many times, one after the other")
    parser.add_argument("--change-info", action="store_true",
                        help="in the first pass, the second frame's depth camera_info at half size")
    parser.add_argument("--flood", type=int, default=0,
                        help="after the replay, this many colour images as fast as they go")
    parser.add_argument("--wait", type=float, default=30.0)
    args = parser.parse_args()

    participant = DomainParticipant(args.domain)
    # A sqlite3 bag written before rosbag2 kept message definitions (the shipped sessions')
    # is read with ROS 2 Humble's standard types.
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with AnyReader([__import__("pathlib").Path(args.bag)], default_typestore=typestore) as reader:
        connections = [c for c in reader.connections if c.msgtype in TYPES]
        writers = {}
        for connection in connections:
            kind = TYPES[connection.msgtype]
            if connection.topic in writers:
                continue
            topic = Topic(participant, "rt" + connection.topic, kind, qos=qos_of(connection.topic))
            writers[connection.topic] = (DataWriter(participant, topic, qos=qos_of(connection.topic)))
        messages = [
            (connection.topic, TYPES[connection.msgtype], timestamp, bytes(raw))
            for connection, timestamp, raw in reader.messages(connections=connections)
        ]
    samples = [(topic, kind, t, raw, checked_sample(kind, raw)) for topic, kind, t, raw in messages]
    print(f"peer: {len(samples)} messages on {len(writers)} topics", flush=True)

    if args.tf_static_first:
        for topic, _, _, _, sample in samples:
            if topic == "/tf_static":
                writers[topic].write(sample)
        samples = [s for s in samples if s[0] != "/tf_static"]
        print("peer: /tf_static sent before any reader", flush=True)

    waited = [name for name in writers if name != "/tf_static" or not args.tf_static_first]
    if not wait_matched(writers, waited, args.wait):
        unmatched = [n for n in waited if not writers[n].get_matched_subscriptions()]
        print(f"peer: no reader matched {unmatched} in {args.wait} s", file=sys.stderr, flush=True)
        return 3
    print("peer: readers matched", flush=True)
    time.sleep(0.5)

    depth_topic = next((t for t, _, _, _, _ in samples if "depth" in t and "camera_info" not in t), None)
    info_topic = depth_topic.rsplit("/", 1)[0] + "/camera_info" if depth_topic else None
    first = samples[0][2] if samples else 0
    period = (samples[-1][2] - first + 33_333_333) if samples else 0
    start = time.monotonic()
    sent_depth = 0
    sent = {}

    def send(topic, kind, sample, raw):
        writers[topic].write(sample)
        count, digest, size, _ = sent.get(topic, (0, hashlib.sha256(), 0, kind))
        digest.update(raw)
        sent[topic] = (count + 1, digest, size + len(raw), kind)

    for lap in range(args.loop):
        frames_this_lap = 0
        for topic, kind, stamp, raw, sample in samples:
            due = start + (lap * period + stamp - first) / 1e9 / args.rate
            pause = due - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            if args.hostile and topic == depth_topic and sent_depth > 0 and lap == 0:
                # Cyclone only sends bytes its type accepts, so the hostile images are well-formed
                # CDR that lie: one with its pixels cut short, one claiming 100000 x 100000 pixels.
                cut = kind.deserialize(raw)
                cut.data = cut.data[:64]
                writers[topic].write(cut)
                time.sleep(2.0)
                huge = kind.deserialize(raw)
                huge.width, huge.height, huge.step = 100000, 100000, 200000
                writers[topic].write(huge)
                print("peer: hostile messages sent", flush=True)
                time.sleep(2.0)
            if args.change_info and lap == 0 and topic == info_topic and frames_this_lap == 1:
                # The calibration of a camera switched to half resolution, mid-stream.
                half = kind.deserialize(raw)
                half.width, half.height = half.width // 2, half.height // 2
                half.k = [v / 2 if i in (0, 2, 4, 5) else v for i, v in enumerate(half.k)]
                raw = half.serialize(use_version_2=False)
                framed = framed_payload(raw)
                half.serialize = lambda **_: framed
                sample = half
                print("peer: camera_info changed", flush=True)
            send(topic, kind, sample, raw)
            if topic == depth_topic:
                sent_depth += 1
                frames_this_lap += 1
    if args.flood:
        colour = next((s for s in samples if "color" in s[0] and "camera_info" not in s[0]), None)
        if colour is not None:
            topic, kind, _, raw, sample = colour
            for _ in range(args.flood):
                send(topic, kind, sample, raw)
            print(f"peer: flooded {args.flood} messages of {len(raw)} bytes", flush=True)
    total = sum(count for count, _, _, _ in sent.values())
    for topic in sorted(sent):
        count, digest, size, kind = sent[topic]
        typename = next(name for name, k in TYPES.items() if k is kind)
        print(f"peer: sent {topic} {typename} {count} {size} {digest.hexdigest()}", flush=True)
    print(f"peer: replayed {total} messages ({sent_depth} frames)", flush=True)
    time.sleep(1.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
