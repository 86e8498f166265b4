#!/usr/bin/env bash
# The main job on the embedded default: no camera or monitor needed. The live pipeline (capture,
# vision, display threads, as the service runs them) on the synthetic camera, composing the
# operator screen into a file-backed framebuffer: out/demo/screen_*.png, screen.y4m, replay.jsonl.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DTELEAID_BUILD_TESTS=OFF
cmake --build build/release --parallel "$(nproc)" --target teleaid
./build/release/teleaid demo --out-dir out/demo "$@"
