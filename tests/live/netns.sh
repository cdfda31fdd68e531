#!/usr/bin/env bash
# Runs a command inside a private network namespace that holds only the loopback, so that no
# DDS packet can leave the machine: `unshare -n`, the loopback up with multicast, and
# 224.0.0.0/4 routed on it. A namespace with any other interface fails the run loudly;
# nothing falls back to the host's interfaces. Needs root.
# PUSHDRAG_NETNS_VETH=1 adds a veth pair whose two ends are both inside the namespace
# (v0 10.199.0.1/24, v1 without address): an interface that is not the loopback, for the
# ROS_LOCALHOST_ONLY test, whose packets still go nowhere but into the namespace.
set -euo pipefail
if [ "${PUSHDRAG_NETNS:-}" != "private" ]; then
    exec unshare --net -- env PUSHDRAG_NETNS=private bash "$0" "$@"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
expected="lo "
if [ "${PUSHDRAG_NETNS_VETH:-}" = "1" ]; then
    ip link add v0 type veth peer name v1
    ip addr add 10.199.0.1/24 dev v0
    ip link set v0 multicast on
    ip link set v0 up
    ip link set v1 up
    expected="lo v0 v1 "
fi
links=$(ip -o link show | awk -F': ' '{print $2}' | sed 's/@.*//' | sort | tr '\n' ' ')
if [ "$links" != "$expected" ]; then
    echo "netns.sh: the namespace holds interfaces [$links], not only [$expected]" >&2
    exit 97
fi
export CYCLONEDDS_URI='<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>'
exec "$@"
