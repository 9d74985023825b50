#!/usr/bin/env bash
# The run command (README): builds and packages the plant FMU, then runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
cargo build --release --workspace
