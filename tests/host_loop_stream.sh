#!/usr/bin/env bash
# The host-loop example fed by an MVN stream over loopback (`retarget replay --loop`): it
# calibrates on the first sample, runs its 200 Hz loop on the newest samples, and every step is
# Ok (its exit status) with samples taken and none lost.
#   host_loop_stream.sh CLI HOST_LOOP MOTION PORT
set -euo pipefail
cli=$1 host_loop=$2 motion=$3 port=$4
"$host_loop" 2 --listen "127.0.0.1:$port" > host_loop.log 2>&1 &
pid=$!
sleep 0.5
"$cli" replay "$motion" --to "127.0.0.1:$port" --loop > replay.log 2>&1 &
replay=$!
status=0
wait $pid || status=$?
kill $replay 2>/dev/null || true
wait $replay 2>/dev/null || true
cat host_loop.log
[ $status -eq 0 ] || exit $status
grep -Eq "stream: [1-9][0-9]* datagrams, [1-9][0-9]* samples, 0 lost" host_loop.log
