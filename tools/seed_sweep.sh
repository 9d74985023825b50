#!/usr/bin/env bash
# Runs every randomized test under 20 seeds (HESS_TEST_SEED = 1..20 unless SEEDS is set) to show
# that none depends on its default seed. Not part of the test command: it takes a while.
#
#     tools/seed_sweep.sh                 # all randomized tests, seeds 1..20
#     SEEDS="7 8 9" tools/seed_sweep.sh   # other seeds
#
# Needs what the test command provides (tools/setup.sh for the venv; the MPC optimality test calls
# CasADi through HESS_PYTHON). Prints one line per (test, seed) and a summary; exits 1 on any red.
set -uo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
export HESS_PYTHON="${HESS_PYTHON:-$PWD/.venv/bin/python}"

SEEDS="${SEEDS:-$(seq 1 20)}"
# package / test target / test name filter: every test that draws random cases
TESTS=(
  "e2e fuzz_c_abi random_call_sequences_keep_to_the_standard"
  "e2e fuzz_fmu_state random_and_mutated_buffers_are_refused_or_yield_a_usable_state"
  "orchestrator fmi_hostile the_parser_survives_arbitrary_and_mutated_text"
  "orchestrator mpc_behaviour constraints_hold_at_the_solution"
  "orchestrator mpc_optimality ''"
  "orchestrator mpc_active_set ''"
  "orchestrator --lib control::mpc::tests::a_certified_point_is_the_optimum_whatever_the_active_set"
)

cargo build --release --workspace --all-targets --quiet || exit 1
failed=0
runs=0
log=$(mktemp)
for t in "${TESTS[@]}"; do
  read -r pkg target name <<<"$t"
  [[ "$name" == "''" ]] && name=""
  if [[ "$target" == --lib ]]; then sel=(--lib); else sel=(--test "$target"); fi
  for seed in $SEEDS; do
    runs=$((runs + 1))
    if HESS_TEST_SEED=$seed cargo test --release --quiet -p "$pkg" "${sel[@]}" -- $name >"$log" 2>&1; then
      printf 'ok    seed %-4s %s %s\n' "$seed" "$target" "$name"
    else
      failed=$((failed + 1))
      printf 'FAIL  seed %-4s %s %s\n' "$seed" "$target" "$name"
      tail -20 "$log" | sed 's/^/      /'
    fi
  done
done
rm -f "$log"
echo "$((runs - failed)) passed, $failed failed"
[[ $failed -eq 0 ]]
