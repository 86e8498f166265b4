#!/usr/bin/env bash
# The main job on the embedded default: no camera or monitor needed. Renders frames with the
# synthetic camera, runs the detector on them and writes pictures a person can look at
# (out/demo/*.png, with the detected target drawn) and the detections (out/demo/detections.jsonl).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DTELEAID_BUILD_TESTS=OFF
cmake --build build/release --parallel "$(nproc)" --target teleaid
./build/release/teleaid demo --out out/demo "$@"
