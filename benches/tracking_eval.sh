#!/usr/bin/env bash
# Tracking accuracy on real data with ONE fixed configuration (docs/tracking.md).
# Data: /work/shared/data/zupt/ (PyShoe VICON trials, MIT via mtahakoroglu/gait-driven-inertial-
# navigation-dataset; x-io Gait-Tracking walks, MIT). Override with DATA=... XIO=...
# Usage: benches/tracking_eval.sh [extra pyshoe_eval args, e.g. --sweep or --filter paper]
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-/work/shared/data/zupt/pyshoe-vicon}
XIO=${XIO:-/work/shared/data/zupt/xio-gait}
cargo run --release -q -p ekf --example pyshoe_eval -- --data "$DATA" --xio "$XIO" "$@"
