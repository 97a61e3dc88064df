#!/usr/bin/env bash
# Instructions per sample of the daemon's pipeline, independent of the host's speed (valgrind's
# callgrind counts instructions, not time; this 2-vCPU VM's speed varies by 2x over a night, see
# BENCHMARKS.md). The load generator's N devices (default 100) are recorded live for S seconds
# (default 5) once, then the recording is replayed under callgrind with calibration, tracking and
# recording, as `benches/daemon_load.sh` runs the daemon.
#
#   benches/daemon_instructions.sh [BIN ...]     (default: this checkout's release build)
#
# Environment: N, SECONDS_PER_RUN, GEN=path of the load generator, INPUT=rec.mcap to replay an
# existing recording (the same input for several builds: give them all on one command line and
# they share it), CHUNK_KIB=K to record the replay's output in chunks of K KiB (`run --chunk-kib`;
# default: the recorder's default), TAP=A,S to attach A live-tap subscribers that read every
# update and S that never read (`--bench-tap A,S`; TAP=1 is 1,1; the build must have the flag).
# The tap publishes at an interval of host time, and under callgrind the daemon runs many times
# slower: its updates are that many times more frequent per sample than in a native run, so the
# per-update part of its cost is overestimated, not hidden.
#
# Reported per sample, by part (inclusive counts of these functions):
#   total        the whole process, the replay's reading of its input included
#   processing   `Engine::handle`: decode, time line, calibration, tracker, hand-over to the recorder
#                (and the tap's collection and publication)
#   tracker      `OnlineTracker::push`, within processing
#   tap          the tap's publication (`Collector::publish`: device states, hand-over), within
#                processing; its per-sample collection is inlined into the station's and not
#                counted here
#   recording    the recording thread: CDR encoding, MCAP records, chunk CRC and zstd
#   zstd         `ZSTD_compress2`, within recording
#   finish       the end of the run: the trackers' final look-ahead (`Station::finish`)
#   input        the replay reading its MCAP input (a live daemon reads sockets instead)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { apt-get update -qq && apt-get install -y -qq valgrind >/dev/null; }
N=${N:-100}
SECS=${SECONDS_PER_RUN:-5}
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release --locked -p basestation --bin basestation --example loadgen >&2
BINS=("$@")
[ ${#BINS[@]} -eq 0 ] && BINS=("$TARGET/release/basestation")
CAL=crates/basestation/tests/data/model_calibration.toml
TAP_ARGS=()
case "${TAP:-}" in
  "") ;;
  1) TAP_ARGS=(--bench-tap 1,1) ;;
  *) TAP_ARGS=(--bench-tap "$TAP") ;;
esac
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
INPUT=${INPUT:-}
CHUNK_ARGS=()
[ -n "${CHUNK_KIB:-}" ] && CHUNK_ARGS=(--chunk-kib "$CHUNK_KIB")
if [ -z "$INPUT" ]; then
  INPUT=$WORK/load.mcap
  PORT=$((7800 + RANDOM % 100))
  "${BINS[0]}" run --quiet --source "tcp-listen:127.0.0.1:$PORT" --calibration "$CAL" \
    --record "$INPUT" --duration "$((SECS + 4))" > /dev/null &
  DPID=$!
  sleep 0.5
  "${GEN:-$TARGET/release/examples/loadgen}" --devices "$N" --connect "127.0.0.1:$PORT" --seconds "$SECS" 2> /dev/null
  wait "$DPID"
fi
echo "input: $INPUT ($(stat -c %s "$INPUT") bytes)"
echo "tap: ${TAP:-none}"
printf '%-40s %8s %11s %9s %7s %10s %7s %7s %7s\n' build total processing tracker tap recording zstd finish input
for B in "${BINS[@]}"; do
  valgrind --tool=callgrind --callgrind-out-file="$WORK/cg.out" "$B" run --quiet \
    --source "file:$INPUT" --calibration "$CAL" --track --record "$WORK/out.mcap" "${CHUNK_ARGS[@]}" \
    "${TAP_ARGS[@]}" \
    > "$WORK/summary.txt" 2> "$WORK/valgrind.txt"
  callgrind_annotate --inclusive=yes "$WORK/cg.out" > "$WORK/inclusive.txt" 2> /dev/null
  python3 - "$B" "$WORK/inclusive.txt" "$WORK/summary.txt" <<'EOF'
import re, sys
build, inc, summary = sys.argv[1], open(sys.argv[2]).read(), open(sys.argv[3]).read()
samples = sum(int(x) for x in re.findall(r"device \d+: (\d+) samples", summary))
def count(pattern):
    for line in inc.splitlines():
        m = re.match(r"\s*([\d,]+) \([ \d.]+%\)\s+(.*)", line)
        if m and re.search(pattern, m.group(2)):
            return int(m.group(1).replace(",", ""))
    return None
parts = {
    "total": r"PROGRAM TOTALS",
    "processing": r"daemon::engine::Engine<S>::handle",
    "tracker": r"ekf::online::OnlineTracker::push ",
    "tap": r"daemon::tap::collect::Collector::publish",
    # crates/daemon/src/writer.rs since the daemon is a library, crates/basestation/src/daemon/
    # writer.rs before (so that older builds can be compared).
    "recording": r"daemon/(src/)?writer\.rs:std::sys::backtrace::__rust_begin_short_backtrace",
    "zstd": r"ZSTD_compress2",
    "finish": r"daemon::station::Station as (basestation::)?daemon::engine::Sink>::finish",
    # The replay thread reads its input through the scanner (replay::run itself may be inlined).
    "input": r"recording::mcap::scan::scan \[",
}
vals = {k: count(p) for k, p in parts.items()}
per = {k: (f"{v / samples:.0f}" if v is not None and samples else "-") for k, v in vals.items()}
print(f"{build[-40:]:<40} {per['total']:>8} {per['processing']:>11} {per['tracker']:>9} "
      f"{per['tap']:>7} {per['recording']:>10} {per['zstd']:>7} {per['finish']:>7} {per['input']:>7}"
      f"   ({samples} samples)")
EOF
done
