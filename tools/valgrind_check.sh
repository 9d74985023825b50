#!/usr/bin/env bash
# Memory checks under valgrind memcheck (run by tools/test.sh after the FMU is packaged):
#  1. 1 000 instantiate/step/free cycles of the plant FMU through the importer
#     (orchestrator/examples/leak_cycles.rs): no definite or indirect leak, no memory error;
#  2. 1 000 instantiate/step/free cycles of the controller FMU, all five arms in turn
#     (orchestrator/examples/controller_leak_cycles.rs; HESS_CONTROLLER_FMU or
#     target/fmu/HessController.fmu);
#  3. the same 1 000 cycles of both FMUs' FMI 3.0 archives (HESS_FMU3, HESS_CONTROLLER_FMU3 or
#     target/fmu/fmi3/), through the importer's FMI 3.0 side;
#  4. the FMU-state deserialization fuzz test (tests/tests/fuzz_fmu_state.rs), whose buffers are
#     exact-size heap allocations: no read out of bounds, no leak;
#  5. the FMI 3.0 call-sequence fuzz test (tests/tests/fuzz_fmi3.rs), fewer cases.
# Needs valgrind (tools/setup.sh installs it) and the packaged FMU (HESS_FMU or
# target/fmu/HessPlant.fmu). Fails with a message if either is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"

if ! command -v valgrind >/dev/null 2>&1; then
  echo "valgrind_check: valgrind is not installed; run tools/setup.sh (it installs it with apt-get)" >&2
  exit 1
fi
FMU="${HESS_FMU:-$PWD/target/fmu/HessPlant.fmu}"
if [ ! -f "$FMU" ]; then
  echo "valgrind_check: $FMU is missing; run \`cargo xtask package-fmu\` or set HESS_FMU" >&2
  exit 1
fi
CONTROLLER_FMU="${HESS_CONTROLLER_FMU:-$PWD/target/fmu/HessController.fmu}"
if [ ! -f "$CONTROLLER_FMU" ]; then
  echo "valgrind_check: $CONTROLLER_FMU is missing; run \`cargo xtask package-controller-fmu\` or set HESS_CONTROLLER_FMU" >&2
  exit 1
fi
FMU3="${HESS_FMU3:-$PWD/target/fmu/fmi3/HessPlant.fmu}"
CONTROLLER_FMU3="${HESS_CONTROLLER_FMU3:-$PWD/target/fmu/fmi3/HessController.fmu}"
for f in "$FMU3" "$CONTROLLER_FMU3"; do
  if [ ! -f "$f" ]; then
    echo "valgrind_check: $f is missing; run \`cargo xtask package-fmi3\` or set HESS_FMU3 / HESS_CONTROLLER_FMU3" >&2
    exit 1
  fi
done
TARGET="${CARGO_TARGET_DIR:-$PWD/target}"
LOGS="$(mktemp -d)"
trap 'rm -rf "$LOGS"' EXIT

VALGRIND=(valgrind --tool=memcheck --leak-check=full --show-leak-kinds=definite,indirect
          --errors-for-leak-kinds=definite,indirect --error-exitcode=1)

run() {
  local name="$1"; shift
  local log="$LOGS/$name.log"
  local started=$SECONDS
  if ! "${VALGRIND[@]}" --log-file="$log" "$@" >"$LOGS/$name.out" 2>&1; then
    cat "$LOGS/$name.out" >&2
    cat "$log" >&2
    echo "valgrind_check: $name: memcheck reported errors or leaks (log above)" >&2
    exit 1
  fi
  echo "valgrind_check: $name ($((SECONDS - started)) s):"
  grep -hE "definitely lost|indirectly lost|possibly lost|still reachable|ERROR SUMMARY|All heap blocks" "$log" \
    | sed 's/^==[0-9]*== */    /'
}

cargo build --release -q -p orchestrator --example leak_cycles
run leak_cycles "$TARGET/release/examples/leak_cycles" "$FMU" 1000
grep -h "cycles done" "$LOGS/leak_cycles.out" | sed 's/^/    /'

cargo build --release -q -p orchestrator --example controller_leak_cycles
run controller_leak_cycles "$TARGET/release/examples/controller_leak_cycles" "$CONTROLLER_FMU" 1000
grep -h "cycles done" "$LOGS/controller_leak_cycles.out" | sed 's/^/    /'

run leak_cycles_fmi3 "$TARGET/release/examples/leak_cycles" "$FMU3" 1000
grep -h "cycles done" "$LOGS/leak_cycles_fmi3.out" | sed 's/^/    /'
run controller_leak_cycles_fmi3 "$TARGET/release/examples/controller_leak_cycles" "$CONTROLLER_FMU3" 1000
grep -h "cycles done" "$LOGS/controller_leak_cycles_fmi3.out" | sed 's/^/    /'

# The executable of the e2e test $1.
test_exe() {
  local exe
  exe=$(cargo test --release -q -p e2e --test "$1" --no-run --message-format=json 2>/dev/null \
    | python3 -c 'import json,sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == sys.argv[1]:
        print(m["executable"])' "$1")
  if [ -z "$exe" ]; then
    echo "valgrind_check: could not build tests/tests/$1.rs" >&2
    exit 1
  fi
  echo "$exe"
}
FUZZ_EXE=$(test_exe fuzz_fmu_state)
HESS_FUZZ_STATE_CASES=300 run fuzz_fmu_state "$FUZZ_EXE" --test-threads 1 --nocapture
grep -hE "test result|flips|buffers tried|refused" "$LOGS/fuzz_fmu_state.out" | sed 's/^/    /'
FUZZ3_EXE=$(test_exe fuzz_fmi3)
HESS_FUZZ_FMI3_CASES=40 run fuzz_fmi3 "$FUZZ3_EXE" --test-threads 1 --nocapture
grep -hE "test result|FMI 3.0 calls" "$LOGS/fuzz_fmi3.out" | sed 's/^/    /'
echo "valgrind_check: ok"
