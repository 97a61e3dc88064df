#!/usr/bin/env bash
# Side-by-side benchmark: allantools (PyPI) vs the `allan` crate / `basestation allan`.
#
# 1. overlapping ADEV, octave taus, 4 h at 340 Hz = 4,896,000 samples (white + RRW, generated
#    here with a fixed seed): wall time of the call (best of REPEATS) in the same run, identical
#    values to 1e-12 relative with equal term counts, and peak RSS of each process
#    (/usr/bin/time -v) against the size of the input array. Ours single-threaded, once with the
#    kernels picked at run time (AVX2+FMA where the CPU has them) and once restricted to baseline
#    x86-64 (SSE2) kernels; both from the default (baseline) build.
# 2. end to end from a CSV file (t,gx,gy,gz): pandas.read_csv + allantools.oadev per column vs
#    `basestation allan --taus octave` (which also does noise identification, EDF and bounds).
#
# Usage: benches/allan_vs_allantools.sh [WORKDIR]   (needs python3 with venv, pip reaching PyPI)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="${1:-${ROOT}/target/allan-bench}"
N="${N:-4896000}"
RATE="${RATE:-340}"
REPEATS="${REPEATS:-3}"
VENV="${VENV:-${WORK}/venv}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-${ROOT}/target}"
mkdir -p "${WORK}"

if [ ! -x "${VENV}/bin/python" ]; then
    python3 -m venv "${VENV}"
    "${VENV}/bin/pip" install --quiet allantools numpy pandas
fi
PY="${VENV}/bin/python"
"${PY}" -c 'import allantools, numpy, pandas; print("allantools", allantools.__version__, "numpy", numpy.__version__, "pandas", pandas.__version__)'

# NATIVE=1 builds the library driver with -C target-cpu=native (AVX/FMA) in a separate target dir.
if [ "${NATIVE:-0}" = 1 ]; then
    (cd "${ROOT}" && RUSTFLAGS="-C target-cpu=native" CARGO_TARGET_DIR="${CARGO_TARGET_DIR}-native" \
        cargo build --release --quiet -p allan --example bench_oadev)
fi
(cd "${ROOT}" && cargo build --release --quiet -p allan --example bench_oadev && cargo build --release --quiet -p basestation)
BENCH="${CARGO_TARGET_DIR}/release/examples/bench_oadev"
[ "${NATIVE:-0}" = 1 ] && BENCH="${CARGO_TARGET_DIR}-native/release/examples/bench_oadev"
BS="${CARGO_TARGET_DIR}/release/basestation"

DATA="${WORK}/static_${N}"
if [ ! -f "${DATA}.f64" ] || [ ! -f "${DATA}.csv" ]; then
    "${PY}" "${ROOT}/benches/allan_bench.py" gen "${DATA}" "${N}" "${RATE}" 1
fi

# Peak resident set size in MiB (time -v reports KiB).
peak_mb() { awk -F': ' '/Maximum resident set size/ {printf "%.1f", $2/1024}' "$1"; }

echo "== 1. OADEV octave on ${N} samples (library call, best of ${REPEATS})"
/usr/bin/time -v "${PY}" "${ROOT}/benches/allan_bench.py" oadev "${DATA}.f64" "${RATE}" "${REPEATS}" \
    > "${WORK}/allantools.json" 2> "${WORK}/allantools.time"
M_LIST=$("${PY}" -c "import json;print(','.join(map(str,json.load(open('${WORK}/allantools.json'))['m'])))")
/usr/bin/time -v "${BENCH}" "${DATA}.f64" "${RATE}" "${REPEATS}" --m "${M_LIST}" \
    > "${WORK}/allan.json" 2> "${WORK}/allan.time"
# The same call restricted to baseline x86-64 kernels (SSE2): what a CPU without AVX2/FMA runs.
"${BENCH}" "${DATA}.f64" "${RATE}" "${REPEATS}" --m "${M_LIST}" --baseline > "${WORK}/allan_baseline.json"
CMP=$("${PY}" "${ROOT}/benches/allan_bench.py" compare "${WORK}/allan.json" "${WORK}/allantools.json")
CMP_B=$("${PY}" "${ROOT}/benches/allan_bench.py" compare "${WORK}/allan_baseline.json" "${WORK}/allantools.json")
T_AT=$("${PY}" -c "import json;print(json.load(open('${WORK}/allantools.json'))['seconds'])")
T_RS=$("${PY}" -c "import json;print(json.load(open('${WORK}/allan.json'))['seconds'])")
T_RB=$("${PY}" -c "import json;print(json.load(open('${WORK}/allan_baseline.json'))['seconds'])")
SIMD=$("${PY}" -c "import json;print(json.load(open('${WORK}/allan.json'))['simd'])")
IN_MB=$("${PY}" -c "print(round(${N}*8/1048576, 1))")
echo "allantools.oadev:            ${T_AT} s, peak RSS $(peak_mb "${WORK}/allantools.time") MiB"
echo "allan crate (${SIMD}):   ${T_RS} s, peak RSS $(peak_mb "${WORK}/allan.time") MiB (input array ${IN_MB} MiB)"
echo "allan crate (baseline SSE2): ${T_RB} s"
"${PY}" -c "print('speed-up: %.1fx (%s), %.1fx (baseline SSE2)' % (${T_AT}/${T_RS}, '${SIMD}', ${T_AT}/${T_RB}))"
echo "agreement: ${CMP}"
echo "agreement (baseline): ${CMP_B}"

echo "== 2. end to end from CSV (t,gx,gy,gz; $(du -m "${DATA}.csv" | cut -f1) MiB)"
/usr/bin/time -v "${PY}" "${ROOT}/benches/allan_bench.py" e2e "${DATA}.csv" "${RATE}" \
    > "${WORK}/e2e_py.json" 2> "${WORK}/e2e_py.time"
/usr/bin/time -v "${BS}" allan "${DATA}.csv" --columns gx,gy,gz --taus octave --quiet \
    --out "${WORK}/e2e_table.csv" --summary "${WORK}/e2e_summary.json" \
    > /dev/null 2> "${WORK}/e2e_rs.time"
wall() { awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; print s}' "$1"; }
W_PY=$(wall "${WORK}/e2e_py.time"); W_RS=$(wall "${WORK}/e2e_rs.time")
echo "pandas.read_csv + allantools (process): ${W_PY} s, peak RSS $(peak_mb "${WORK}/e2e_py.time") MiB"
echo "basestation allan (process):            ${W_RS} s, peak RSS $(peak_mb "${WORK}/e2e_rs.time") MiB"
"${PY}" -c "print('end-to-end speed-up: %.1fx' % (${W_PY}/${W_RS}))"
