#!/usr/bin/env bash
# Checks tools/sweep-slurm.sh on a real, throwaway single-node Slurm on this machine:
#
#  1. a tiny sweep submitted with `tools/sweep-slurm.sh submit` (array job + merge job) gives,
#     byte for byte, the files of the same sweep run directly with `hess sweep`;
#  2. with one shard failing on purpose, Slurm cancels the merge job (it is not left pending) and
#     `tools/sweep-slurm.sh status` tells the user that it was not merged, and why.
#
# Installs slurm-wlm and munge with apt-get if missing. Starts munged, slurmctld and slurmd as
# child processes with a configuration generated in a temporary folder (own ports, own munge
# socket and key: it neither needs nor touches a system Slurm), and stops them by PID on exit,
# failure included. Builds nothing: needs target/release/hess and target/fmu/HessPlant.fmu.
# Exits non-zero with a message on any failure, Slurm not starting included (never skips).
# SLURM_CHECK_TIMEOUT (s, default 180) bounds each wait.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
export PATH="$PATH:/usr/sbin:/sbin" # the daemons live there; not on every user's PATH

TARGET_DIR="${CARGO_TARGET_DIR:-target}"
[[ "$TARGET_DIR" == /* ]] || TARGET_DIR="$ROOT/$TARGET_DIR"
HESS_BIN="$TARGET_DIR/release/hess"
FMU_FILE="$ROOT/target/fmu/HessPlant.fmu" # where `cargo xtask package-fmu` writes it
TIMEOUT="${SLURM_CHECK_TIMEOUT:-180}"
SHARDS=3
FAILING_SHARD=2
WORK=""         # the temporary folder: configuration, state, logs, sweeps
PIDS=()         # the daemons started, in start order
NAMES=()        # and their names
NODE=""         # this node's name in slurm.conf
MUNGE_SOCKET="" # our munged's socket
FAILED_BECAUSE=""

say() { echo "slurm_check: $*"; }
fail() {
  echo "slurm_check: FAIL: $*" >&2
  FAILED_BECAUSE=$* # said again after the daemons' logs, last
  exit 1
}

check_artefacts() {
  [[ -x "$HESS_BIN" ]] ||
    fail "$HESS_BIN not found: build it with \`cargo build --release -p orchestrator --bin hess\`"
  [[ -f "$FMU_FILE" ]] || fail "$FMU_FILE not found: build it with \`cargo xtask package-fmu\`"
}

install_slurm() {
  local cmd missing=()
  for cmd in munged munge slurmctld slurmd sbatch squeue scontrol sinfo; do
    command -v "$cmd" >/dev/null 2>&1 || missing+=("$cmd")
  done
  [[ ${#missing[@]} -eq 0 ]] && return
  say "installing slurm-wlm and munge with apt-get (missing: ${missing[*]})"
  local sudo=""
  [[ "$(id -u)" -eq 0 ]] || sudo="sudo -n" # -n: no password prompt (no stdin in CI)
  if ! { $sudo apt-get update -qq &&
    $sudo env DEBIAN_FRONTEND=noninteractive \
      apt-get install -y -qq --no-install-recommends slurm-wlm munge; } >"$WORK/apt.log" 2>&1; then
    tail -n 20 "$WORK/apt.log" >&2
    fail "apt-get install slurm-wlm munge failed (log above)"
  fi
  for cmd in "${missing[@]}"; do
    command -v "$cmd" >/dev/null 2>&1 || fail "$cmd still missing after installing slurm-wlm and munge"
  done
}

# Two TCP ports nobody listens on (the kernel picks them), so that a system Slurm or a second run
# of this check at the same time does not collide with this one.
free_ports() {
  python3 -c '
import socket
socks = [socket.socket() for _ in range(2)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(*(s.getsockname()[1] for s in socks))'
}

start_daemon() { # NAME COMMAND...: start in the foreground mode, in the background
  local name=$1
  shift
  "$@" </dev/null >"$WORK/log/$name.out" 2>&1 &
  PIDS+=($!)
  NAMES+=("$name")
}

# Poll COMMAND once a second until it succeeds; fail after TIMEOUT s or when a daemon died.
wait_until() { # DESCRIPTION COMMAND...
  local what=$1 deadline=$((SECONDS + TIMEOUT)) k
  shift
  until "$@" >/dev/null 2>&1; do
    for k in "${!PIDS[@]}"; do
      kill -0 "${PIDS[$k]}" 2>/dev/null ||
        fail "${NAMES[$k]} (pid ${PIDS[$k]}) died while waiting for $what"
    done
    ((SECONDS < deadline)) || fail "timed out after ${TIMEOUT} s waiting for $what"
    sleep 1
  done
}

# (Only once the socket exists: the munge client retries for a minute when it does not.)
munge_answers() { [[ -S "$MUNGE_SOCKET" ]] && munge -n -S "$MUNGE_SOCKET" | unmunge -S "$MUNGE_SOCKET"; }

start_munge() {
  mkdir -m 700 "$WORK/munge"
  dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$WORK/munge/munge.key"
  start_daemon munged munged --foreground --key-file="$WORK/munge/munge.key" \
    --socket="$MUNGE_SOCKET" --pid-file="$WORK/run/munged.pid" \
    --log-file="$WORK/log/munged.log" --seed-file="$WORK/munge/seed"
  wait_until "munged to answer" munge_answers
}

write_slurm_conf() {
  local host ctld_port slurmd_port node user
  host=$(hostname -s)
  user=$(id -un)
  read -r ctld_port slurmd_port < <(free_ports) || true
  [[ -n "$slurmd_port" ]] || fail "found no free TCP ports (python3 -c ... bind)"
  # slurmd -C: this node's real CPUs, sockets/cores/threads and memory, the line slurm.conf
  # wants (a node configured with more than it has is drained).
  node=$(slurmd -C | head -n 1)
  [[ "$node" == NodeName=* ]] || fail "slurmd -C printed no node line: $node"
  node="NodeName=$host NodeAddr=127.0.0.1 ${node#NodeName=* }"
  cat >"$SLURM_CONF" <<EOF
# Generated by tools/slurm_check.sh: a single-node cluster on localhost, all under $WORK.
ClusterName=hesscheck
SlurmctldHost=$host(127.0.0.1)
# Ports the kernel found free: no clash with a system Slurm (6817/6818) or another run.
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
# The daemons run as whoever runs the check (root in CI); jobs run as the same user.
SlurmUser=$user
SlurmdUser=$user
# Our own munged, with its own key, on its own socket.
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# A container: no systemd, no cgroups to delegate. Track job processes through /proc, bind no
# tasks to CPUs, gather no accounting (there is no slurmdbd either).
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
# Allocate single CPUs (not whole nodes), so that shards run side by side; memory is not a
# consumable resource here.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
# A node that was down (a previous run killed hard) comes back as soon as its slurmd registers.
ReturnToService=2
# Keep finished jobs in the controller for an hour: without accounting, squeue/scontrol are the
# only place where tools/sweep-slurm.sh status can read their final states.
MinJobAge=3600
# Cancelled jobs get SIGKILL 5 s after SIGTERM (default 30 s), so cleaning up is quick.
KillWait=5
# No mail on this machine.
MailProg=/bin/true
$node State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  NODE=$host
}

node_idle() { [[ "$(sinfo --noheader --nodes="$NODE" --format=%T)" == idle ]]; }

start_slurm() {
  mkdir -p "$WORK/state" "$WORK/spool"
  write_slurm_conf
  start_daemon slurmctld slurmctld -D -f "$SLURM_CONF"
  wait_until "slurmctld to answer (scontrol ping)" scontrol ping
  start_daemon slurmd slurmd -D -f "$SLURM_CONF"
  wait_until "node $NODE to be idle (sinfo)" node_idle
  say "Slurm $(sinfo --version | cut -d' ' -f2) up: node $NODE, $(
    sinfo --noheader --nodes="$NODE" --format='%c CPUs, %m MB'
  )"
}

# 12 short runs (2 amplitudes x 2 noise levels x 2 seeds + the MPC- points), about a second of
# CPU in all: the point is the plumbing, not the physics.
write_sweep_config() {
  cat >"$WORK/sweep.toml" <<EOF
# tools/slurm_check.sh: a tiny version of presets/sweep-paper.toml
base = "$ROOT/presets/paper.toml"
i_ex_a = [1.0, 4.0]
noise_levels = [1.0, 2.0]
seeds = [3, 17]
duration_s = 20.0
baseline = true
feed_back_r_s = false
EOF
}

# Submit the sweep from folder DIR (the Slurm logs land there, the results in DIR/out) with the
# binary HESS and wait until `status` says it is finished; leaves its exit status in STATUS_RC and
# its output in DIR/status.txt.
submit_and_wait() { # DIR HESS
  local dir=$1 hess=$2 deadline=$((SECONDS + TIMEOUT))
  mkdir -p "$dir"
  (cd "$dir" && N=$SHARDS CPUS=1 CONFIG="$WORK/sweep.toml" OUT=out HESS="$hess" FMU="$FMU_FILE" \
    "$ROOT/tools/sweep-slurm.sh" submit) >"$dir/submit.txt" ||
    fail "tools/sweep-slurm.sh submit failed: $(cat "$dir/submit.txt")"
  sed 's/^/  | /' "$dir/submit.txt"
  grep -Eq '^shard array job: +[0-9]+ ' "$dir/submit.txt" ||
    fail "submit did not print the array job's id, labelled"
  grep -Eq '^merge job: +[0-9]+ ' "$dir/submit.txt" ||
    fail "submit did not print the merge job's id, labelled"
  read -r _ MERGE_ID <"$dir/out/slurm-job-ids"
  while :; do
    STATUS_RC=0
    (cd "$dir" && OUT=out "$ROOT/tools/sweep-slurm.sh" status) >"$dir/status.txt" 2>&1 ||
      STATUS_RC=$?
    [[ $STATUS_RC -eq 3 ]] || break
    ((SECONDS < deadline)) || fail "timed out after ${TIMEOUT} s: $(cat "$dir/status.txt")"
    sleep 1
  done
}

job_state() { scontrol --oneliner show job "$1" | grep -o 'JobState=[A-Z_]*' | head -n 1; }

# Every file the merge wrote is the same as the direct run's, and no file is missing; the direct
# run also keeps its rows as sweep.part-1-of-1.json, the Slurm one its shards' in parts/.
compare_outputs() { # SLURM_OUT DIRECT_OUT
  local f merged direct
  merged=$(find "$1" -type f ! -path "$1/parts/*" ! -name slurm-job-ids -printf '%P\n' | sort)
  direct=$(find "$2" -type f ! -name sweep.part-1-of-1.json -printf '%P\n' | sort)
  [[ "$merged" == "$direct" ]] || fail "the Slurm sweep and the direct one wrote different files:" \
    "$(diff <(echo "$merged") <(echo "$direct"))"
  [[ -n "$merged" ]] || fail "the sweeps wrote no files"
  while read -r f; do
    cmp "$1/$f" "$2/$f" || fail "$f differs between the Slurm sweep and the direct one"
  done <<<"$merged"
  say "ok: the merge wrote the direct run's files, byte for byte: ${merged//$'\n'/ }"
}

check_sweep_matches_direct_run() {
  local dir="$WORK/ok"
  say "1. tiny sweep as $SHARDS Slurm shards + merge, and directly"
  submit_and_wait "$dir" "$HESS_BIN"
  [[ $STATUS_RC -eq 0 ]] || fail "the Slurm sweep did not complete: $(cat "$dir/status.txt")"
  [[ -f "$dir/slurm-hess-sweep-merge-$MERGE_ID.out" ]] ||
    fail "no merge log slurm-hess-sweep-merge-$MERGE_ID.out in $dir"
  if compgen -G "$dir/*4294967294*" >/dev/null; then
    fail "a log is still named after task 4294967294: $(ls "$dir")"
  fi
  (cd "$WORK" && "$HESS_BIN" sweep --config "$WORK/sweep.toml" --fmu "$FMU_FILE" \
    --out "$WORK/direct" --quiet --threads 2) >"$WORK/direct.txt" ||
    fail "hess sweep (direct) failed: $(cat "$WORK/direct.txt")"
  compare_outputs "$dir/out" "$WORK/direct"
}

check_failed_shard_cancels_merge() {
  local dir="$WORK/fail" wrapper="$WORK/hess-failing-shard" deadline state
  say "2. the same with shard $FAILING_SHARD failing"
  cat >"$wrapper" <<EOF
#!/usr/bin/env bash
# hess, except in array task $FAILING_SHARD (tools/slurm_check.sh)
if [[ "\${SLURM_ARRAY_TASK_ID:-}" == $FAILING_SHARD ]]; then
  echo "slurm_check: shard $FAILING_SHARD fails on purpose" >&2
  exit 1
fi
exec "$HESS_BIN" "\$@"
EOF
  chmod +x "$wrapper"
  submit_and_wait "$dir" "$wrapper"
  deadline=$((SECONDS + TIMEOUT))
  while state=$(job_state "$MERGE_ID") && [[ "$state" == JobState=PENDING ]]; do
    ((SECONDS < deadline)) || fail "merge job $MERGE_ID still pending after ${TIMEOUT} s"
    sleep 1
  done
  [[ "$state" == JobState=CANCELLED ]] ||
    fail "merge job $MERGE_ID is $state, expected CANCELLED (a shard failed)"
  # What the user sees, now that Slurm has cancelled it.
  STATUS_RC=0
  (cd "$dir" && OUT=out "$ROOT/tools/sweep-slurm.sh" status) >"$dir/status.txt" 2>&1 ||
    STATUS_RC=$?
  sed 's/^/  | /' "$dir/status.txt"
  [[ $STATUS_RC -eq 1 ]] || fail "status exited with $STATUS_RC, expected 1 (failed)"
  grep -q "NOT merged" "$dir/status.txt" || fail "status does not say the sweep was not merged"
  grep -q "shard $FAILING_SHARD FAILED" "$dir/status.txt" ||
    fail "status does not name the failed shard $FAILING_SHARD"
  grep -q "merge job $MERGE_ID CANCELLED" "$dir/status.txt" ||
    fail "status does not say the merge job was cancelled"
  [[ ! -e "$dir/out/sweep.csv" ]] || fail "a partial sweep was merged anyway"
  say "ok: merge job $MERGE_ID cancelled, status names shard $FAILING_SHARD"
}

# On any exit: cancel what is left in our cluster, stop the daemons by PID (newest first), keep
# the folder when something failed.
cleanup() {
  local rc=$? k pid deadline log
  trap - EXIT
  if [[ ${#PIDS[@]} -gt 0 ]] && scontrol ping >/dev/null 2>&1; then
    scancel --user="$(id -un)" >/dev/null 2>&1 || true
    deadline=$((SECONDS + 15))
    while [[ -n "$(squeue --noheader --states=RUNNING,COMPLETING 2>/dev/null)" ]] &&
      ((SECONDS < deadline)); do sleep 1; done
  fi
  for ((k = ${#PIDS[@]} - 1; k >= 0; k--)); do
    pid=${PIDS[$k]}
    kill -TERM "$pid" 2>/dev/null || continue
    deadline=$((SECONDS + 10))
    while kill -0 "$pid" 2>/dev/null && ((SECONDS < deadline)); do sleep 0.2; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  if [[ $rc -ne 0 && -n "$WORK" ]]; then
    for log in "$WORK"/log/*.out; do # the daemons' stderr: all they logged
      [[ -f "$log" ]] || continue
      echo "--- last lines of $log" >&2
      tail -n 12 "$log" >&2
    done
    echo "slurm_check: FAIL: ${FAILED_BECAUSE:-exit status $rc}; everything is kept in $WORK" >&2
  elif [[ -n "$WORK" ]]; then
    rm -rf "$WORK"
  fi
  exit "$rc"
}

main() {
  local started=$SECONDS
  check_artefacts
  # Our cluster only: no inherited job or client settings (the check may run inside a job).
  unset "${!SLURM_@}" "${!SBATCH_@}" "${!SQUEUE_@}" "${!SINFO_@}" "${!SCONTROL_@}"
  WORK=$(mktemp -d "${TMPDIR:-/tmp}/hess-slurm-check.XXXXXX")
  trap cleanup EXIT
  trap 'FAILED_BECAUSE=interrupted; exit 130' INT TERM
  # munged refuses a socket in a folder that not everybody can search (the key stays in a
  # private one).
  chmod 755 "$WORK"
  mkdir -p "$WORK/log" "$WORK/run"
  chmod 755 "$WORK/run"
  MUNGE_SOCKET="$WORK/run/munge.socket"
  export SLURM_CONF="$WORK/slurm.conf"
  install_slurm
  start_munge
  start_slurm
  write_sweep_config
  check_sweep_matches_direct_run
  check_failed_shard_cancels_merge
  say "passed in $((SECONDS - started)) s"
}

main "$@"
