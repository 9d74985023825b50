#!/usr/bin/env bash
# The test command (README): installs what it needs, then runs every check. Fails on the first error.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"

step() { printf '\n=== %s ===\n' "$*"; }

step "setup"
tools/setup.sh
export HESS_PYTHON="$PWD/.venv/bin/python"

step "format and lints"
cargo fmt --all --check
cargo clippy --workspace --all-targets --release -- -D warnings

step "plant and controller FMUs: model descriptions up to date, package the plant"
cargo xtask model-description --check
cargo xtask package-fmu
export HESS_FMU="$PWD/target/fmu/HessPlant.fmu"

step "controller FMU and system: package (HessController.fmu, HessSystem.ssp)"
cargo xtask package-controller-fmu
cargo xtask package-ssp
export HESS_CONTROLLER_FMU="$PWD/target/fmu/HessController.fmu"
export HESS_SSP="$PWD/target/fmu/HessSystem.ssp"

step "unit, integration and end-to-end tests (fmpy cross-checks included)"
cargo test --workspace --release

step "memory checks under valgrind (leaks over 1 000 FMU cycles, FMU-state deserialization)"
tools/valgrind_check.sh

echo
echo "all checks passed"
