#!/usr/bin/env bash
# Daemon load benchmark: N simulated devices at 640 samples/s over loopback TCP into one
# `basestation run` process doing decode, live calibration, live ZUPT tracking and MCAP recording.
#
#   benches/daemon_load.sh [N ...]        (default: 50 100 200 400 600 800 1000)
#
# Environment: SECONDS_PER_RUN (default 20), RECORD=0 to run without the MCAP recorder, BIN=path
# to run another build of the daemon (to compare builds on the same host),
# GAITS=K the number of distinct walks dealt to the devices (default 16: their stances spread
# over a stride, as independent pedestrians' are; GAITS=1: every device walks in step),
# SYNC=1 to have all devices send in the same instant (default: their packet phases spread over
# the 6.25 ms packet period, as independent devices' are; see the generator's docs),
# REF=1 to measure the host's speed before and after the series with the tracker reference
# (`cargo bench -p ekf --bench throughput -- daemon/online_640hz_1000_devices`; this 2-vCPU
# VM's speed follows its neighbours, and a series is only comparable beside its reference;
# REF_BIN=path runs that bench from a fixed build's binary instead, e.g. an older commit's
# `target/release/deps/throughput-*`, so that references stay comparable across builds),
# TRANSPORT=udp to send over loopback UDP (`--source udp:…`, one socket per receiver) instead of
# TCP (no acknowledgements from the daemon's core, yet the same CPU within the noise at 1000
# devices, BENCHMARKS.md; a datagram the socket buffer cannot take is dropped and shows as
# missing samples),
# HUGEPAGES=1 to run the daemon with glibc's transparent-huge-page tunable
# (GLIBC_TUNABLES=glibc.malloc.hugetlb=1: a thousand trackers' state is ~100 MB, and on 4 KiB
# pages every device switch also misses the TLB), DETECTOR=shoe|adaptive (default adaptive,
# the tracker default), TAP=A,S to attach A live-tap subscribers that read every update and S
# that never read (`basestation run --bench-tap A,S`, a hidden benchmark flag; TAP=1 is 1,1):
# alternate runs with and without it to measure what the tap costs, GEN=path to run another
# build of the load generator, CORE (default 0) is the core
# the daemon is pinned to (all its threads: readers, processing, recording); the generator runs
# on the other core. CORE=none runs both unpinned (the daemon may then use both cores).
#
# For each N it reports: whether every sample arrived and was recorded (zero loss inside the
# daemon: no bytes dropped at the input queue, no sample missing on any device, no message the
# recording thread could not take), the daemon's CPU use (user + sys over
# the run, in cores) and per device, its peak RSS, and the p50/p99 latency from frame arrival to
# pose output measured inside the daemon, over the whole run and (steady_p99_ms) for frames
# arriving 5 s or more after the first pose's (the start allocates every device's state and
# aligns every tracker at once). cpu_cores is the whole run's CPU (start, shutdown and the
# trackers' final look-ahead included) over the data's duration; steady_cpu is the CPU of the
# steady middle of the run (5 s after the generator starts to 1 s before its data ends), which
# is what the load needs for as long as it lasts. rec_backlog is the recording thread's largest
# backlog as a share of its queue's room (4 s of a thousand devices): a lossless run near 100 %
# only got through because it ended; one at a few % keeps up for as long as the load lasts.
# steal_ms is the time the hypervisor took the daemon's core away during the run (/proc/stat);
# slow_in counts the inputs (reads) the processing thread took over 5 ms to handle after the first
# 5 s: a high p99 with none was spent waiting for the core or in the input queue. The generator (crates/basestation/examples/loadgen.rs)
# simulates the model's walk once and re-addresses its frames for every device.
set -euo pipefail
cd "$(dirname "$0")/.."
NS=("$@")
[ ${#NS[@]} -eq 0 ] && NS=(50 100 200 400 600 800 1000)
SECS=${SECONDS_PER_RUN:-20}
CORE=${CORE:-0}
DETECTOR=${DETECTOR:-adaptive}
# BUILD=0 skips the build (BIN= and GEN= name binaries built elsewhere, e.g. while another
# build holds the target directory).
[ "${BUILD:-1}" = 0 ] || cargo build --release --locked -p basestation --bin basestation --example loadgen >&2
TARGET=${CARGO_TARGET_DIR:-target}
BIN=${BIN:-$TARGET/release/basestation}
GEN=${GEN:-$TARGET/release/examples/loadgen}
TAP_ARGS=()
case "${TAP:-}" in
  "") ;;
  1) TAP_ARGS=(--bench-tap 1,1) ;;
  *) TAP_ARGS=(--bench-tap "$TAP") ;;
esac
CAL=crates/basestation/tests/data/model_calibration.toml
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
if [ "$CORE" = none ]; then
  PIN_D=(); PIN_G=()
else
  OTHER=$(( CORE == 0 ? 1 : 0 ))
  PIN_D=(taskset -c "$CORE"); PIN_G=(taskset -c "$OTHER")
fi
echo "machine: $(nproc) cores, $(uname -m), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "each run: $SECS s of data per device; daemon pinned to core $CORE; detector $DETECTOR; record=${RECORD:-1}; synchronous=${SYNC:-0}; gaits=${GAITS:-16}; hugepages=${HUGEPAGES:-0}; transport=${TRANSPORT:-tcp}; tap=${TAP:-none}"
reference() {
  [ "${REF:-0}" = 1 ] || return 0
  local r
  if [ -n "${REF_BIN:-}" ]; then
    r=$({ "$REF_BIN" --bench 'daemon/online_640hz_1000_devices$' 2>/dev/null || true; } \
      | grep thrpt | head -1 | sed 's/.*\[//; s/\]//' || true)
  else
    r=$({ cargo bench --locked -q -p ekf --bench throughput -- 'daemon/online_640hz_1000_devices$' \
      2>/dev/null || true; } | grep thrpt | head -1 | sed 's/.*\[//; s/\]//' || true)
  fi
  echo "tracker reference ($1): ${r:-failed} (low, estimate, high; samples/s)"
}
reference before
printf '%6s %10s %9s %10s %11s %9s %9s %9s %13s %11s %12s %9s %8s\n' N samples/s lossless cpu_cores us/sample rss_MB p50_ms p99_ms steady_p99_ms steady_cpu rec_backlog steal_ms slow_in
# Time the hypervisor ran something else on the daemon's core (the "steal" column of /proc/stat),
# ms: a run with a high p99 but spare CPU may have lost its core to the host for a while.
STEAL_ROW=cpu$CORE
[ "$CORE" = none ] && STEAL_ROW=cpu
steal() { awk -v r="$STEAL_ROW" '$1 == r {print $9}' /proc/stat; }
PORT=7790
for N in "${NS[@]}"; do
  PORT=$((PORT + 1))
  SRC="tcp-listen:127.0.0.1:$PORT"; UDP_ARGS=()
  case "${TRANSPORT:-tcp}" in
    tcp) ;;
    udp) SRC="udp:127.0.0.1:$PORT"; UDP_ARGS=(--udp) ;;
    *) echo "TRANSPORT must be tcp or udp" >&2; exit 2 ;;
  esac
  REC_ARGS=(--record "$WORK/load.mcap")
  [ "${RECORD:-1}" = 0 ] && REC_ARGS=()
  # The daemon runs a little longer than the generator so that the tail is processed.
  ENV_D=()
  [ "${HUGEPAGES:-0}" = 1 ] && ENV_D=(env GLIBC_TUNABLES=glibc.malloc.hugetlb=1)
  STEAL0=$(steal)
  "${PIN_D[@]}" "${ENV_D[@]}" /usr/bin/time -v -o "$WORK/time.txt" \
    "$BIN" run --quiet --source "$SRC" --calibration "$CAL" --track \
    --track-detector "$DETECTOR" "${REC_ARGS[@]}" "${TAP_ARGS[@]}" --duration "$((SECS + 8))" \
    > "$WORK/daemon.txt" 2> "$WORK/daemon.err" &
  DPID=$!
  sleep 0.5
  SYNC_ARGS=()
  [ "${SYNC:-0}" = 1 ] && SYNC_ARGS=(--synchronous)
  "${PIN_G[@]}" "$GEN" --devices "$N" --connect "127.0.0.1:$PORT" --seconds "$SECS" --gaits "${GAITS:-16}" "${SYNC_ARGS[@]}" "${UDP_ARGS[@]}" \
    2> "$WORK/gen.txt" &
  GPID=$!
  # The daemon's CPU in the steady middle of the run: from 5 s after the generator started (it
  # first simulates its walks; the daemon then allocates every device and aligns every tracker)
  # to 1 s before its data ends, read from /proc (user + system ticks of all its threads).
  STEADY=-
  if [ "$SECS" -ge 10 ]; then
    sleep 5
    BPID=$(pgrep -P "$DPID" -f basestation | head -1 || true)
    T0=$(awk '{print $14 + $15}' "/proc/$BPID/stat" 2>/dev/null || echo)
    sleep $((SECS - 6))
    T1=$(awk '{print $14 + $15}' "/proc/$BPID/stat" 2>/dev/null || echo)
    if [ -n "$T0" ] && [ -n "$T1" ]; then
      STEADY=$(python3 -c "print(f'{($T1 - $T0) / $(getconf CLK_TCK) / ($SECS - 6):.2f}')")
    fi
  fi
  wait "$GPID"
  wait "$DPID"
  echo "$STEADY" > "$WORK/steady_cpu.txt"
  echo $(( ($(steal) - STEAL0) * 1000 / $(getconf CLK_TCK) )) > "$WORK/steal_ms.txt"
  python3 - "$N" "$SECS" "$WORK" <<'EOF'
import re, sys
n, secs, work = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
d = open(f"{work}/daemon.txt").read()
t = open(f"{work}/time.txt").read()
counts = [int(x) for x in re.findall(r"device \d+: (\d+) samples", d)]
missing = sum(int(x) for x in re.findall(r"(\d+) missing in", d))
dropped = re.search(r"(\d+) bytes dropped inside the daemon", d)
unrecorded = re.search(r"(\d+) messages not recorded", d)
expected = round(640 * secs)
lossless = (len(counts) == n and all(c == expected for c in counts) and missing == 0
            and dropped is None and unrecorded is None)
user = float(re.search(r"User time \(seconds\): ([\d.]+)", t).group(1))
sys_ = float(re.search(r"System time \(seconds\): ([\d.]+)", t).group(1))
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1024
lat = re.search(r"p50 ([\d.]+) ms, p99 ([\d.]+) ms", d)
steady = re.search(r"after the first \d+ s: p50 ([\d.]+) ms, p99 ([\d.]+) ms", d)
backlog = re.search(r"recording backlog: peak \d+ messages \((\d+) %", d)
slow = re.search(r"inputs taking over \d+ ms to process after the first \d+ s: (\d+)", d)
# CPU over the data period (the daemon idles for the extra seconds at the end).
cores = (user + sys_) / secs
samples = sum(counts)
us = (user + sys_) / max(samples, 1) * 1e6
print(f"{n:6d} {samples / secs:10.0f} {str(lossless):>9} {cores:10.2f} {us:11.2f} {rss:9.0f} "
      f"{lat.group(1) if lat else '-':>9} {lat.group(2) if lat else '-':>9} "
      f"{steady.group(2) if steady else '-':>13} {open(f'{work}/steady_cpu.txt').read().strip():>11} "
      f"{(backlog.group(1) + ' %') if backlog else '-':>12} "
      f"{open(f'{work}/steal_ms.txt').read().strip():>9} {slow.group(1) if slow else '-':>8}")
if not lossless:
    print(f"       (devices {len(counts)}/{n}, samples {samples}/{n * expected}, missing {missing}, "
          f"dropped {dropped.group(1) if dropped else 0} bytes, "
          f"{unrecorded.group(1) if unrecorded else 0} messages not recorded)")
EOF
done
reference after
