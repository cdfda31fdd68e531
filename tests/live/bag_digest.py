"""Opens a ROS 2 bag folder with rosbags (an independent reader) and prints, per topic, what
tests/live/peer.py prints of what it sent: `sent TOPIC TYPE COUNT BYTES SHA256` (the sha256
of the topic's raw CDR messages, concatenated in their order in the bag), then the QoS of
each topic as rosbags read it from metadata.yaml: `qos TOPIC RELIABILITY DURABILITY DEPTH`.
"""

import hashlib
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader


def main():
    with Reader(Path(sys.argv[1])) as reader:
        sent = {}
        for connection, _, raw in reader.messages():
            count, digest, size, typename = sent.get(
                connection.topic, (0, hashlib.sha256(), 0, connection.msgtype)
            )
            digest.update(raw)
            sent[connection.topic] = (count + 1, digest, size + len(raw), typename)
        for topic in sorted(sent):
            count, digest, size, typename = sent[topic]
            print(f"sent {topic} {typename} {count} {size} {digest.hexdigest()}")
        for connection in sorted(reader.connections, key=lambda c: c.topic):
            for qos in connection.ext.offered_qos_profiles:
                print(
                    f"qos {connection.topic} {qos.reliability.name.lower()} "
                    f"{qos.durability.name.lower()} {qos.depth}"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
