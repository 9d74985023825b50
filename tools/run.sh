#!/usr/bin/env bash
# The run command (README): builds and packages the plant FMU, then regenerates the paper's
# results on the built-in default scenario (`paper` preset, Manhattan bus cycle) into out/reproduce:
# report.md, summary.json, figures/*.png and one folder of CSVs per arm.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
# What packaging needs on a fresh clone: zig, cargo-zigbuild, binutils. The run needs the linux64
# binary only (`cargo xtask package-fmu` without --platforms adds win64 and darwin64: the tests do).
tools/setup.sh --packaging
cargo xtask package-fmu --platforms linux64
cargo build --release -p orchestrator --bin hess
./target/release/hess reproduce --fmu target/fmu/HessPlant.fmu --out out/reproduce --drift "$@"
