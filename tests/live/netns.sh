#!/usr/bin/env bash
# Runs a command inside a private network namespace that holds only the loopback, so that no
# DDS packet can leave the machine: `unshare -n`, the loopback up with multicast, and
# 224.0.0.0/4 routed on it. A namespace with any other interface fails the run loudly;
# nothing falls back to the host's interfaces. Needs root.
set -euo pipefail
if [ "${PUSHDRAG_NETNS:-}" != "private" ]; then
    exec unshare --net -- env PUSHDRAG_NETNS=private bash "$0" "$@"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
links=$(ip -o link show | awk -F': ' '{print $2}' | sed 's/@.*//' | sort | tr '\n' ' ')
if [ "$links" != "lo " ]; then
    echo "netns.sh: the namespace holds interfaces [$links], not only lo" >&2
    exit 97
fi
export CYCLONEDDS_URI='<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General></Domain></CycloneDDS>'
exec "$@"
