#!/usr/bin/env bash
# One live replay, run inside tests/live/netns.sh: `pushdrag live --json-lines` and the
# Cyclone DDS peer (tests/live/peer.py) on one domain; then SIGINT ends pushdrag.
# Usage: replay.sh PUSHDRAG PYTHON BAG DOMAIN OUTDIR [late|hostile|plain|restart|flood|change-info|node]
# PEER_RATE: the replay's speed (1 = as recorded); PEER_ARGS: more arguments of the peer;
# LIVE_ARGS: more arguments of `pushdrag live`. Before the SIGINT, live's VmRSS and VmHWM
# (/proc/PID/status) are written to OUTDIR/live.mem.
set -uo pipefail
pushdrag=$1 python=$2 bag=$3 domain=$4 out=$5 mode=${6:-plain}
here=$(cd "$(dirname "$0")" && pwd)
[ "${PUSHDRAG_NETNS:-}" = "private" ] || { echo "replay.sh: not in the private namespace" >&2; exit 98; }
ip -o link show > "$out/links.txt"
read -r -a extra_peer <<< "${PEER_ARGS:-}"
read -r -a extra_live <<< "${LIVE_ARGS:-}"
peer_args=(--bag "$bag" --domain "$domain" --rate "${PEER_RATE:-1}" "${extra_peer[@]}")
case $mode in
    late) peer_args+=(--tf-static-first) ;;
    hostile) peer_args+=(--hostile) ;;
    change-info) peer_args+=(--change-info --loop 2) ;;
esac
start_live() {
    "$pushdrag" live --domain "$domain" --json-lines "${extra_live[@]}" \
        > "$out/live.jsonl" 2> "$out/live.err" &
    live=$!
}
case $mode in
    late)
        "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer.log" 2>&1 &
        peer=$!
        sleep 2
        start_live
        wait $peer; echo $? > "$out/peer.rc"
        ;;
    restart)
        # The first peer is killed (no goodbye on the wire) once it has replayed the bag; a
        # second one, a new participant, replays it again.
        start_live
        "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer1.log" 2>&1 &
        peer=$!
        for _ in $(seq 600); do
            grep -q "^peer: replayed" "$out/peer1.log" && break
            sleep 0.1
        done
        kill -KILL $peer 2>/dev/null; wait $peer 2>/dev/null
        "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer.log" 2>&1
        echo $? > "$out/peer.rc"
        ;;
    node)
        # `pushdrag node` (LIVE_ARGS its arguments) instead of live, and an independent
        # subscriber of its topics (NODE_NAME, NODE_TARGETS: the targets' ids) that writes
        # what it receives to OUTDIR/node.jsonl; the parameter client's replies go to
        # OUTDIR/params.jsonl.
        listener_args=(--domain "$domain" --node "/${NODE_NAME:-pushdrag}")
        for target in ${NODE_TARGETS:-}; do listener_args+=(--target "$target"); done
        "$python" "$here/node_listener.py" "${listener_args[@]}" \
            > "$out/node.jsonl" 2> "$out/listener.err" &
        listener=$!
        for _ in $(seq 100); do
            grep -q '"listening"' "$out/node.jsonl" && break
            sleep 0.1
        done
        "$pushdrag" node --domain "$domain" "${extra_live[@]}" \
            > "$out/live.jsonl" 2> "$out/live.err" &
        live=$!
        # The replay starts once the listener has matched the node's writers.
        for _ in $(seq 300); do
            grep -q '"matched"' "$out/node.jsonl" && break
            sleep 0.1
        done
        "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer.log" 2>&1
        echo $? > "$out/peer.rc"
        if [ -n "${NODE_PARAMS:-}" ]; then
            # NODE_PARAMS: the parameter calls (tests/live/node_params.py) made once the
            # first replay is planned; then the bag is replayed again.
            sleep 2
            read -r -a param_calls <<< "$NODE_PARAMS"
            "$python" "$here/node_params.py" --domain "$domain" --node "/${NODE_NAME:-pushdrag}" \
                "${param_calls[@]}" > "$out/params.jsonl" 2> "$out/params.err"
            echo $? > "$out/params.rc"
            "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer2.log" 2>&1
        fi
        sleep 2
        kill -INT "$listener" 2>/dev/null
        wait "$listener"
        ;;
    *)
        start_live
        "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer.log" 2>&1
        echo $? > "$out/peer.rc"
        ;;
esac
grep -E '^(VmRSS|VmHWM)' "/proc/$live/status" > "$out/live.mem" 2>/dev/null
kill -INT "$live" 2>/dev/null
wait "$live"; echo $? > "$out/live.rc"
