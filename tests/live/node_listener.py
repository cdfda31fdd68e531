"""An independent ROS 2 subscriber of `pushdrag node`'s topics for the node tests: Eclipse
Cyclone DDS (its Python binding) reads `~/decisions` (std_msgs/String), `~/target_{id}/path`
(nav_msgs/Path), `~/blocks` (MarkerArray), `/diagnostics`, `/rosout` and `/parameter_events`
and `ros_discovery_info` (types in node_types.py) with the node's QoS. Each message is one JSON line on standard
output: {"topic", "decision"}, {"topic", "frame_id", "stamp_ns", "positions"}, {"topic",
"markers"}, {"topic", "status"}, {"topic", "level", "name", "msg"} or {"topic", "node", "new",
"changed"} or {"topic", "gid", "nodes"}.
SIGINT or SIGTERM ends it.

Run only inside the private network namespace of tests/live/netns.sh.
"""

import argparse
import json
import signal
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from rosbags.typesys import Stores, get_typestore

from node_types import (DiagnosticArray, Log, MarkerArray, ParameterEvent,
                        ParticipantEntitiesInfo, Path, String)


# ROS 2 Humble's own definitions (rosbags' store): a check of the layouts independent of
# node_types.py's.
HUMBLE = get_typestore(Stores.ROS2_HUMBLE)


def plain_value(value):
    return {2: value.integer_value, 3: value.double_value}.get(value.type, None)


def line_of(topic, sample):
    """One received message as a JSON-able dict."""
    if isinstance(sample, String):
        return {"topic": topic, "decision": json.loads(sample.data)}
    if isinstance(sample, Path):
        return {
            "topic": topic,
            "frame_id": sample.header.frame_id,
            "stamp_ns": sample.header.stamp.sec * 1_000_000_000 + sample.header.stamp.nanosec,
            "positions": [[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                          for p in sample.poses],
        }
    if isinstance(sample, MarkerArray):
        return {
            "topic": topic,
            "markers": [{
                "frame_id": m.header.frame_id,
                "stamp_ns": m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                "ns": m.ns, "id": m.id, "type": m.type, "action": m.action,
                "position": [m.pose.position.x, m.pose.position.y, m.pose.position.z],
                "scale": [m.scale.x, m.scale.y, m.scale.z],
                "alpha": m.color.a,
                "points": [[p.x, p.y, p.z] for p in m.points],
            } for m in sample.markers],
            # The same bytes read with Humble's MarkerArray definition.
            "humble": [{"ns": m.ns, "type": m.type, "points": len(m.points), "text": m.text,
                        "mesh_resource": m.mesh_resource}
                       for m in HUMBLE.deserialize_cdr(
                           sample.serialize(use_version_2=False),
                           "visualization_msgs/msg/MarkerArray").markers],
        }
    if isinstance(sample, DiagnosticArray):
        return {"topic": topic, "status": [{
            "level": s.level, "name": s.name, "message": s.message,
            "values": {kv.key: kv.value for kv in s.values}} for s in sample.status]}
    if isinstance(sample, Log):
        return {"topic": topic, "level": sample.level, "name": sample.name, "msg": sample.msg}
    if isinstance(sample, ParameterEvent):
        return {"topic": topic, "node": sample.node,
                "new": {p.name: plain_value(p.value) for p in sample.new_parameters},
                "changed": {p.name: plain_value(p.value) for p in sample.changed_parameters}}
    if isinstance(sample, ParticipantEntitiesInfo):
        return {"topic": topic, "gid": bytes(sample.gid.data).hex(), "nodes": [{
            "namespace": n.node_namespace, "name": n.node_name,
            "readers": len(n.reader_gid_seq), "writers": len(n.writer_gid_seq)}
            for n in sample.node_entities_info_seq]}
    return {"topic": topic, "unknown": repr(sample)}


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
    # /rosout as rclcpp publishes it: transient local, so the node's first lines still come.
    latched = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1000),
    )
    participant = DomainParticipant(args.domain)
    node = args.node.rstrip("/")
    topics = [(f"{node}/decisions", String, qos), (f"{node}/blocks", MarkerArray, qos),
              ("/diagnostics", DiagnosticArray, qos), ("/rosout", Log, latched),
              ("/parameter_events", ParameterEvent, qos)]
    topics += [(f"{node}/target_{target}/path", Path, qos) for target in args.target]
    readers = [(topic, DataReader(participant, Topic(participant, f"rt{topic}", kind, qos=q), qos=q))
               for topic, kind, q in topics]
    # The graph entries ROS 2's tools read (`ros2 node list`), as rmw subscribes to them.
    graph_qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
    )
    readers.append(("ros_discovery_info", DataReader(participant, Topic(
        participant, "ros_discovery_info", ParticipantEntitiesInfo, qos=graph_qos), qos=graph_qos)))
    print(json.dumps({"listening": [topic for topic, _ in readers]}), flush=True)
    # Once the node's decisions and blocks writers are matched, say so: the replay starts
    # then (what a writer sends before its subscriber has matched it never reaches it).
    waiting = [reader for topic, reader in readers if topic in (f"{node}/decisions", f"{node}/blocks")]
    started = time.monotonic()
    while not stop and time.monotonic() - started < args.seconds:
        if waiting and all(reader.get_matched_publications() for reader in waiting):
            waiting = []
            print(json.dumps({"matched": True}), flush=True)
        for topic, reader in readers:
            for sample in reader.take(N=100):
                line = line_of(topic, sample)
                print(json.dumps(line), flush=True)
        time.sleep(0.01)
    return 0


if __name__ == "__main__":
    sys.exit(main())
