#!/usr/bin/env bash
# One live replay, run inside tests/live/netns.sh: `pushdrag live --json-lines` and the
# Cyclone DDS peer (tests/live/peer.py) on one domain; then SIGINT ends pushdrag.
# Usage: replay.sh PUSHDRAG PYTHON BAG DOMAIN OUTDIR [late|hostile|plain]
# (PEER_RATE: the replay's speed, 1 = as recorded.)
set -uo pipefail
pushdrag=$1 python=$2 bag=$3 domain=$4 out=$5 mode=${6:-plain}
here=$(cd "$(dirname "$0")" && pwd)
[ "${PUSHDRAG_NETNS:-}" = "private" ] || { echo "replay.sh: not in the private namespace" >&2; exit 98; }
ip -o link show > "$out/links.txt"
peer_args=(--bag "$bag" --domain "$domain" --rate "${PEER_RATE:-1}")
case $mode in
    late) peer_args+=(--tf-static-first) ;;
    hostile) peer_args+=(--hostile) ;;
esac
start_live() {
    "$pushdrag" live --domain "$domain" --json-lines > "$out/live.jsonl" 2> "$out/live.err" &
    live=$!
}
if [ "$mode" = late ]; then
    "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer.log" 2>&1 &
    peer=$!
    sleep 2
    start_live
    wait $peer; echo $? > "$out/peer.rc"
else
    start_live
    "$python" "$here/peer.py" "${peer_args[@]}" > "$out/peer.log" 2>&1
    echo $? > "$out/peer.rc"
fi
kill -INT "$live" 2>/dev/null
wait "$live"; echo $? > "$out/live.rc"
