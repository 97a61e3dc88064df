#!/usr/bin/env bash
# Tracking accuracy with ONE fixed configuration (docs/tracking.md).
#
#   benches/tracking_eval.sh [pyshoe_eval args]   real data: 14 PyShoe VICON trials + x-io walks
#       e.g. --smooth (RTS smoother), --sweep (detector grid + leave-one-out), --filter paper
#   benches/tracking_eval.sh sim                  the device model's walk (3 x 20 m, 640 Hz, seed 1):
#       calibrated by the real calibration path (simulated cube + mag-rotation runs of the same
#       device, `basestation calibrate accel|gyro|mag`, as the default run does), uncalibrated,
#       and with a perfect sensor model (every systematic error set to zero), for both filters.
#
# Data: ../shared/data/zupt/ beside the repository (PyShoe VICON trials, MIT via
# mtahakoroglu/gait-driven-inertial-navigation-dataset; x-io Gait-Tracking walks, MIT).
# Override with DATA=... XIO=... (relative paths are taken from the repository root).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${1:-}" != "sim" ]]; then
    DATA=${DATA:-../shared/data/zupt/pyshoe-vicon}
    XIO=${XIO:-../shared/data/zupt/xio-gait}
    exec cargo run --release -q -p ekf --example pyshoe_eval -- --data "$DATA" --xio "$XIO" "$@"
fi

[[ -n "${NOBUILD:-}" ]] || cargo build --release -q -p basestation
B="${CARGO_TARGET_DIR:-target}/release/basestation"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
"$B" simulate cube --quiet --out "$W/cube.csv" >/dev/null
"$B" simulate mag-rotation --quiet --out "$W/magr.csv" >/dev/null
"$B" calibrate accel "$W/cube.csv" --out "$W/cal.toml" >/dev/null
"$B" calibrate gyro "$W/cube.csv" --out "$W/cal.toml" --gyro-method imu-tk >/dev/null
"$B" calibrate mag "$W/magr.csv" --out "$W/cal.toml" >/dev/null
"$B" simulate walk --quiet --out "$W/walk.csv" >/dev/null
PERFECT=()
for k in accel.scale_sigma gyro.scale_sigma mag.scale_sigma accel.bias_sigma gyro.bias_sigma \
    accel.misalignment_sigma_deg gyro.misalignment_sigma_deg gyro_temp_error_sigma_c \
    mag.cross_sigma mag.hard_iron_sigma_ut; do
    PERFECT+=(--set "device.$k=0")
done
"$B" simulate walk --quiet --out "$W/perfect.csv" "${PERFECT[@]}" >/dev/null

row() { # label input truth args...
    local label=$1 in=$2 truth=$3
    shift 3
    "$B" track "$in" --reference "$truth" --out "$W/traj.csv" "$@" | awk -v l="$label" '
        /ARMSE-2D/ {a=$3} /error std at 4 Hz/ {s=$6} /final error 2-D/ {f=$6}
        /velocity error RMS/ {v=$6; m=$9}
        END {printf "| %s | %s | %s | %s | %s / %s |\n", l, a, s, f, v, m}'
}
C=(--calibration "$W/cal.toml")
echo "| run | ARMSE-2D (m) | error std at 4 Hz (m) | final 2-D (m) | velocity error RMS / max (m/s) |"
echo "|---|---|---|---|---|"
row "ESKF + adaptive, calibrated" "$W/walk.csv" "$W/walk.truth.csv" "${C[@]}"
row "ESKF + adaptive, calibrated, --smooth" "$W/walk.csv" "$W/walk.truth.csv" "${C[@]}" --smooth
row "paper filter + adaptive, calibrated" "$W/walk.csv" "$W/walk.truth.csv" "${C[@]}" --filter paper --detector adaptive
row "paper filter + gyro norm 0.6 rad/s, calibrated" "$W/walk.csv" "$W/walk.truth.csv" "${C[@]}" --filter paper
row "paper filter, no ZUPT (Fig. 29), calibrated" "$W/walk.csv" "$W/walk.truth.csv" "${C[@]}" --filter paper --detector gyro --threshold 1e-9
row "ESKF + adaptive, uncalibrated" "$W/walk.csv" "$W/walk.truth.csv"
row "paper filter + adaptive, uncalibrated" "$W/walk.csv" "$W/walk.truth.csv" --filter paper --detector adaptive
row "ESKF + adaptive, uncalibrated, --gyro-bias-from-rest" "$W/walk.csv" "$W/walk.truth.csv" --gyro-bias-from-rest
row "paper filter + adaptive, uncalibrated, --gyro-bias-from-rest" "$W/walk.csv" "$W/walk.truth.csv" --filter paper --detector adaptive --gyro-bias-from-rest
row "ESKF + adaptive, perfect sensor model" "$W/perfect.csv" "$W/perfect.truth.csv"
row "paper filter + adaptive, perfect sensor model" "$W/perfect.csv" "$W/perfect.truth.csv" --filter paper --detector adaptive
if [[ -n "${PLOTS:-}" ]]; then
    mkdir -p "$PLOTS"
    "$B" track "$W/walk.csv" "${C[@]}" --reference "$W/walk.truth.csv" --out "$W/t.csv" --plot "$PLOTS/track_sim_walk_eskf_calibrated.png" >/dev/null
    "$B" track "$W/walk.csv" "${C[@]}" --reference "$W/walk.truth.csv" --out "$W/t.csv" --filter paper --detector adaptive --plot "$PLOTS/track_sim_walk_paper_calibrated.png" >/dev/null
    "$B" track "$W/walk.csv" --reference "$W/walk.truth.csv" --out "$W/t.csv" --filter paper --detector adaptive --plot "$PLOTS/track_sim_walk_paper_uncalibrated.png" >/dev/null
    "$B" track "$W/walk.csv" "${C[@]}" --reference "$W/walk.truth.csv" --out "$W/t.csv" --filter paper --detector gyro --threshold 1e-9 --plot "$PLOTS/track_sim_walk_paper_no_zupt.png" >/dev/null
    "$B" track "$W/walk.csv" --reference "$W/walk.truth.csv" --out "$W/t.csv" --gyro-bias-from-rest --plot "$PLOTS/track_sim_walk_eskf_uncalibrated_rest_bias.png" >/dev/null
fi
