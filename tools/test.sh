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

step "plant and controller FMUs: model descriptions up to date, package (linux64 portable, win64, darwin64; native linux64 too, to compare)"
cargo xtask model-description --check
cargo xtask package-fmu
cargo xtask package-fmu --native --out-dir target/fmu/native
export HESS_FMU="$PWD/target/fmu/HessPlant.fmu"
export HESS_FMU_NATIVE="$PWD/target/fmu/native/HessPlant.fmu"

step "controller FMU and system: package (HessController.fmu, HessSystem.ssp)"
cargo xtask package-controller-fmu
cargo xtask package-ssp
export HESS_CONTROLLER_FMU="$PWD/target/fmu/HessController.fmu"
export HESS_SSP="$PWD/target/fmu/HessSystem.ssp"

step "FMI 3.0 archives of both FMUs (the same binaries, FMI 3.0 model descriptions and platform tuples)"
cargo xtask package-fmi3
export HESS_FMU3="$PWD/target/fmu/fmi3/HessPlant.fmu"
export HESS_CONTROLLER_FMU3="$PWD/target/fmu/fmi3/HessController.fmu"

step "Windows build of the importer (hess.exe, for the win64 binaries under Wine)"
cargo xtask windows-importer
export HESS_WINDOWS_HESS="$PWD/target/platforms/x86_64-win7-windows-gnu/release/hess.exe"
# The tests' Wine prefix (made once by tests/tests/wine.rs with wineboot --init).
export HESS_WINEPREFIX="$PWD/target/wine"

step "unit, integration and end-to-end tests (fmpy cross-checks and the Wine runs included)"
cargo test --workspace --release

step "fuzzed C-ABI sequences and FMU-state bytes against the packaged binary"
# The same tests as above, calling the .so that users get instead of the linked Rust exports.
so_dir="$(mktemp -d)"
trap 'rm -rf "$so_dir"' EXIT
"$HESS_PYTHON" -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extract(sys.argv[2], sys.argv[3])' \
  "$HESS_FMU" binaries/linux64/HessPlant.so "$so_dir"
HESS_FUZZ_SO="$so_dir/binaries/linux64/HessPlant.so" \
  cargo test --release -p e2e --test fuzz_c_abi --test fuzz_fmu_state --test fuzz_fmi3 -- --nocapture

step "memory checks under valgrind (leaks over 1 000 FMU cycles in FMI 2.0 and 3.0, FMU-state deserialization, FMI 3.0 call sequences)"
tools/valgrind_check.sh

echo
echo "all checks passed"
