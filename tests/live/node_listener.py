"""An independent ROS 2 subscriber of `pushdrag node`'s topics for the node tests: Eclipse
Cyclone DDS (its Python binding) reads `~/decisions` (std_msgs/String) and
`~/target_{id}/path` (nav_msgs/Path), the types declared here as IDL structs with ROS 2's
DDS names, with the node's QoS (reliable, volatile). Each message is one JSON line on
standard output: {"topic", "decision"} or {"topic", "frame_id", "stamp_ns", "positions"}.
SIGINT or SIGTERM ends it.

Run only inside the private network namespace of tests/live/netns.sh.
"""

import argparse
import json
import signal
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import float64, int32, sequence, uint32
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@final
@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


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
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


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


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--node", required=True, help="the node's full name, e.g. /planner")
    parser.add_argument("--target", action="append", default=[], help="a target id")
    parser.add_argument("--seconds", type=float, default=120.0)
    args = parser.parse_args()

    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(100),
    )
    participant = DomainParticipant(args.domain)
    node = args.node.rstrip("/")
    readers = [(f"{node}/decisions", DataReader(
        participant, Topic(participant, f"rt{node}/decisions", String, qos=qos), qos=qos))]
    for target in args.target:
        topic = f"{node}/target_{target}/path"
        readers.append((topic, DataReader(
            participant, Topic(participant, f"rt{topic}", Path, qos=qos), qos=qos)))
    print(json.dumps({"listening": [topic for topic, _ in readers]}), flush=True)
    started = time.monotonic()
    while not stop and time.monotonic() - started < args.seconds:
        for topic, reader in readers:
            for sample in reader.take(N=100):
                if isinstance(sample, String):
                    line = {"topic": topic, "decision": json.loads(sample.data)}
                else:
                    line = {
                        "topic": topic,
                        "frame_id": sample.header.frame_id,
                        "stamp_ns": sample.header.stamp.sec * 1_000_000_000
                        + sample.header.stamp.nanosec,
                        "positions": [
                            [p.pose.position.x, p.pose.position.y, p.pose.position.z]
                            for p in sample.poses
                        ],
                    }
                print(json.dumps(line), flush=True)
        time.sleep(0.01)
    return 0


if __name__ == "__main__":
    sys.exit(main())
