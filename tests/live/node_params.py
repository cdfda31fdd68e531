"""An independent ROS 2 parameter client of `pushdrag node` for the node tests: Eclipse Cyclone
DDS (its Python binding) calls the node's parameter services as rmw_cyclonedds does (topics
`rq/NODE/SERVICERequest` and `rr/NODE/SERVICEReply`, the request header first), and prints
each reply as one JSON line: {"service", "call", "reply"}.

  node_params.py --domain N --node /planner [--describe K] [--get K] [--types K] [--list]
                 [--set K=V] [--atomic K=V,K=V]   (in the order given; V with a `.` a double)

Run only inside the private network namespace of tests/live/netns.sh.
"""

import argparse
import json
import random
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import uint64

from node_types import SERVICES, Parameter, ParameterValue


def value_of(text):
    if "." in text or "e" in text.lower():
        return ParameterValue(3, False, 0, float(text), "", [], [], [], [], [])
    return ParameterValue(2, False, int(text), 0.0, "", [], [], [], [], [])


def parameters_of(assignments):
    out = []
    for assignment in assignments.split(","):
        key, text = assignment.split("=", 1)
        out.append(Parameter(key, value_of(text)))
    return out


def plain(value):
    """An IDL sample as JSON-able values."""
    if hasattr(value, "__dataclass_fields__"):
        return {name: plain(getattr(value, name)) for name in value.__dataclass_fields__}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


class Client:
    def __init__(self, participant, node, service):
        request_type, reply_type = SERVICES[service]
        qos = Qos(
            Policy.Reliability.Reliable(duration(milliseconds=100)),
            Policy.Durability.Volatile,
            Policy.History.KeepLast(10),
            Policy.DataRepresentation(use_cdrv0_representation=True),
        )
        self.service = service
        self.writer = DataWriter(participant, Topic(
            participant, f"rq{node}/{service}Request", request_type, qos=qos), qos=qos)
        self.reader = DataReader(participant, Topic(
            participant, f"rr{node}/{service}Reply", reply_type, qos=qos), qos=qos)
        self.request_type = request_type
        self.client = random.getrandbits(63)
        self.sequence = 0

    def call(self, seconds=20.0, **fields):
        started = time.monotonic()
        # The server's request reader and reply writer both matched, as rclcpp's
        # wait_for_service waits.
        while not (self.writer.get_matched_subscriptions() and self.reader.get_matched_publications()):
            if time.monotonic() - started > seconds:
                raise SystemExit(f"node_params: {self.service} not found in {seconds} s")
            time.sleep(0.05)
        self.sequence += 1
        self.writer.write(self.request_type(self.client, self.sequence, **fields))
        while time.monotonic() - started < seconds:
            for reply in self.reader.take(N=10):
                if reply.client == self.client and reply.sequence_number == self.sequence:
                    return reply
            time.sleep(0.01)
        raise SystemExit(f"node_params: no reply from {self.service} in {seconds} s")


@final
@dataclass
class CutRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    client: uint64


def garbage(participant, node):
    """Sends a request that is not one (8 bytes, where the header alone is 16) and counts the
    replies on the service's reply topic in the next 1.5 s (a reply would be a defect)."""
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )
    writer = DataWriter(participant, Topic(
        participant, f"rq{node}/get_parametersRequest", CutRequest, qos=qos), qos=qos)
    _, reply_type = SERVICES["get_parameters"]
    reader = DataReader(participant, Topic(
        participant, f"rr{node}/get_parametersReply", reply_type, qos=qos), qos=qos)
    started = time.monotonic()
    while not (writer.get_matched_subscriptions() and reader.get_matched_publications()):
        if time.monotonic() - started > 20:
            raise SystemExit("node_params: get_parameters not found in 20 s")
        time.sleep(0.05)
    writer.write(CutRequest(12345))
    replies = 0
    waited = time.monotonic()
    while time.monotonic() - waited < 1.5:
        replies += len(reader.take(N=10))
        time.sleep(0.01)
    return {"replies": replies}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--node", required=True)
    parser.add_argument("--set", dest="calls", action="append", type=lambda v: ("set", v))
    parser.add_argument("--atomic", dest="calls", action="append", type=lambda v: ("atomic", v))
    parser.add_argument("--get", dest="calls", action="append", type=lambda v: ("get", v))
    parser.add_argument("--describe", dest="calls", action="append", type=lambda v: ("describe", v))
    parser.add_argument("--types", dest="calls", action="append", type=lambda v: ("types", v))
    parser.add_argument("--list", dest="calls", action="append_const", const=("list", ""))
    parser.add_argument("--garbage", dest="calls", action="append_const", const=("garbage", ""),
                        help="a get_parameters request cut short after its header's first field")
    args = parser.parse_args()
    participant = DomainParticipant(args.domain)
    node = args.node.rstrip("/")
    clients = {}

    def client(service):
        if service not in clients:
            clients[service] = Client(participant, node, service)
        return clients[service]

    for kind, text in args.calls or []:
        if kind == "set":
            service, reply = "set_parameters", client("set_parameters").call(
                parameters=parameters_of(text))
        elif kind == "atomic":
            service, reply = "set_parameters_atomically", client(
                "set_parameters_atomically").call(parameters=parameters_of(text))
        elif kind == "get":
            service, reply = "get_parameters", client("get_parameters").call(names=text.split(","))
        elif kind == "describe":
            service, reply = "describe_parameters", client("describe_parameters").call(
                names=text.split(","))
        elif kind == "types":
            service, reply = "get_parameter_types", client("get_parameter_types").call(
                names=text.split(","))
        elif kind == "garbage":
            service, reply = "get_parameters", garbage(participant, node)
        else:
            service, reply = "list_parameters", client("list_parameters").call(prefixes=[], depth=0)
        print(json.dumps({"service": service, "call": text, "reply": plain(reply)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
