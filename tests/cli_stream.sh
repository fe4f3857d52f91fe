#!/usr/bin/env bash
# `retarget replay` into `retarget stream` over loopback writes the joints `retarget run` writes
# for the same samples (the recording as the stream carries it: --save-sent), byte for byte,
# when no datagram is lost: the stream's decoding, time base and steps are the file's. The
# joint references it sends reach the example listener, one datagram per sample.
#   cli_stream.sh CLI LISTENER ROBOT MAP MOTION WORK_DIR PORT
set -euo pipefail
cli=$1 listener=$2 robot=$3 map=$4 motion=$5 work=$6 port=$7
cd "$work"
rm -f stream.csv run.csv stream.log listener.log
"$cli" replay "$motion" --save-sent stream_sent.mvnx
"$listener" "127.0.0.1:$((port + 1))" --idle 5 > listener.log 2>&1 &
listener_pid=$!
"$cli" stream --listen "127.0.0.1:$port" --robot "$robot" --map "$map" \
  --calibration stream_sent.mvnx --idle-exit 2 --out stream.csv \
  --send "127.0.0.1:$((port + 1))" > stream.log 2>&1 &
pid=$!
for _ in $(seq 600); do  # set-up done (slow under the sanitizers): it says so
  grep -q "retargeting the MVN stream" stream.log && break
  kill -0 $pid 2>/dev/null || { cat stream.log; exit 1; }
  sleep 0.1
done
"$cli" replay "$motion" --to "127.0.0.1:$port"
wait $pid || { cat stream.log; exit 1; }
cat stream.log
grep -q " 0 lost, 0 late" stream.log || { echo "datagrams lost on loopback: not comparable"; exit 1; }
"$cli" run --robot "$robot" --map "$map" --motion stream_sent.mvnx --out run.csv > /dev/null
cmp stream.csv run.csv
echo "stream and run: $(wc -l < run.csv) lines, identical"
# Against `run` on the original file, whose values a float does not carry: the joints within
# 3e-7 rad (7.7e-8 measured on iCub and test_mocap).
"$cli" run --robot "$robot" --map "$map" --motion "$motion" --out original.csv > /dev/null
awk -F, 'NR == FNR { if (FNR > 1) for (j = 2; j <= NF; ++j) a[FNR, j] = $j; next }
         FNR > 1 { for (j = 2; j <= NF; ++j) { d = $j - a[FNR, j]; if (d < 0) d = -d;
                                                if (d > m) m = d } }
         END { printf "stream against run on the original file: %.3g rad at most\n", m;
               exit !(m < 3e-7) }' stream.csv original.csv
wait $listener_pid || { cat listener.log; exit 1; }
cat listener.log
# One datagram per sample, then the held posture while the stream is silent, none missing.
frames=$(($(wc -l < run.csv) - 1))
read -r received held gaps < <(sed -n 's/^received \([0-9]*\) joint datagrams (\([0-9]*\) held, \([0-9]*\) sequence gaps.*/\1 \2 \3/p' listener.log)
[ "$((received - held))" -eq "$frames" ] && [ "$held" -gt 0 ] && [ "$gaps" -eq 0 ]
