#!/usr/bin/env bash
# The SLURM tests (CTest label `slurm`): against a real one-node cluster started for the test
# from Debian's packages (tools/slurm-cluster.sh) in a scratch folder and stopped on every way
# out (trap).
#
#   test_slurm.sh CELLSPREAD SOURCE_DIR SCRATCH sweep
#     submits the three cases of tests/data/slurm_sweep.toml as one job array, requeues one of
#     them while it runs (scontrol requeue), waits, and checks that the requeued case resumed
#     from its checkpoint and that every case's /series and /snapshots datasets are bitwise
#     those of a local `run -j 2` of the same sweep; then that a second submission submits
#     nothing (every case complete) and that `cellspread status` lists them complete.
#   test_slurm.sh CELLSPREAD SOURCE_DIR SCRATCH figures
#     submits `cellspread figures --only fig7` with a short t_end (one run) and checks that the
#     drawing job depends on it (afterok), starts only after it and draws the figure; then that
#     when the run fails, the drawing job is cancelled (--kill-on-invalid-dep) and draws nothing.
#
# Exit 77 (CTest's SKIP_RETURN_CODE) only when SLURM's or munge's programs are not installed.
set -euo pipefail

if [ $# -ne 4 ]; then
  echo "usage: $0 CELLSPREAD SOURCE_DIR SCRATCH sweep|figures" >&2
  exit 2
fi
cellspread=$1
source_dir=$2
scratch=$3
mode=$4
export PATH="$PATH:/usr/sbin"

missing=()
for program in munged slurmctld slurmd sbatch scontrol squeue scancel; do
  command -v "$program" >/dev/null 2>&1 || missing+=("$program")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "SKIP: SLURM is not installed (missing ${missing[*]}); tools/install-deps.sh installs slurmctld slurmd slurm-client munge"
  exit 77
fi

# Seconds (one decimal) since a `date +%s.%N` reading.
seconds_since() {
  awk -v start="$1" -v now="$(date +%s.%N)" 'BEGIN { printf "%.1f", now - start }'
}

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

rm -rf "$scratch"
mkdir -p "$scratch"
# The cluster's folder is short and under /tmp: munge's and slurmd's sockets live in it, and a
# socket's path is limited to 107 bytes (a deep build tree would exceed it).
cluster=$(mktemp -d /tmp/cellspread-slurm.XXXXXX)
stop_cluster() {
  bash "$source_dir/tools/slurm-cluster.sh" stop "$cluster" || true
  # Kept for a failed test's post-mortem: the daemons' logs.
  rm -rf "$scratch/cluster-logs"
  cp -r "$cluster/log" "$scratch/cluster-logs" 2>/dev/null || true
  rm -rf "$cluster"
}
trap stop_cluster EXIT
started=$(date +%s.%N)
eval "$(bash "$source_dir/tools/slurm-cluster.sh" start "$cluster")"
echo "cluster up in $(seconds_since "$started") s (SLURM_CONF=$SLURM_CONF)"

# Runs share the machine's cores with other tests: one thread each, waiting passively.
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive

# One field of `scontrol show job -o` for a job (an array task: JOB_TASK), e.g. JobState.
job_field() {
  scontrol show job -o "$1" 2>/dev/null | head -n 1 | tr ' ' '\n' | sed -n "s/^$2=//p"
}

# Waits (up to $2 s, polling) until no task of job $1 is pending, running, completing or requeued.
wait_for_job() {
  local job=$1 limit=$2 waited=0
  while scontrol show job -o "$job" 2>/dev/null |
    grep -q -E "JobState=(PENDING|RUNNING|CONFIGURING|COMPLETING|REQUEUED|REQUEUE_HOLD|REQUEUE_FED|RESIZING|SUSPENDED)"; do
    sleep 0.5
    waited=$((waited + 1))
    [ $waited -le $((2 * limit)) ] || fail "job $job not finished after $limit s: $(scontrol show job -o "$job")"
  done
}

# Waits (up to $2 s) until file $1 exists.
wait_for_file() {
  local waited=0
  until [ -e "$1" ]; do
    sleep 0.1
    waited=$((waited + 1))
    [ $waited -le $((10 * $2)) ] || fail "$1 did not appear in $2 s"
  done
}

# Every dataset under /series and /snapshots of two results files, bit for bit (their bytes);
# provenance (times, hosts, the job) differs and is not compared.
compare_results() {
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import sys
import h5py
import numpy as np

def datasets(path):
    found = {}
    with h5py.File(path, "r") as f:
        for group in ("series", "snapshots"):
            if group not in f:
                continue
            def visit(name, item):
                if isinstance(item, h5py.Dataset):
                    found[group + "/" + name] = np.asarray(item[()])
            f[group].visititems(visit)
    return found

a, b = datasets(sys.argv[1]), datasets(sys.argv[2])
if sorted(a) != sorted(b):
    sys.exit("datasets differ: only in %s: %s; only in %s: %s" % (sys.argv[1], sorted(set(a) - set(b)),
                                                                   sys.argv[2], sorted(set(b) - set(a))))
different = [name for name in a if a[name].dtype != b[name].dtype or a[name].shape != b[name].shape
             or a[name].tobytes() != b[name].tobytes()]
if different:
    sys.exit("not bitwise equal: %s" % ", ".join(sorted(different)))
print("bitwise equal: %d datasets (%d snapshots)" % (len(a), len([n for n in a if n.startswith("snapshots/")])))
EOF
}

sweep_test() {
  local study="$source_dir/tests/data/slurm_sweep.toml"
  local out="$scratch/slurm" local_out="$scratch/local"
  local submitted
  submitted=$(date +%s.%N)
  "$cellspread" run "$study" --scheduler slurm --out "$out" | tee "$scratch/submit.out"
  local job
  job=$(sed -n 's/.*as SLURM job array \([0-9]*\).*/\1/p' "$scratch/submit.out")
  [ -n "$job" ] || fail "no job id in the submission's output"
  [ -x "$out/.slurm/sweep.sbatch" ] || fail "no batch script $out/.slurm/sweep.sbatch"
  [ "$(wc -l <"$out/.slurm/jobs")" -eq 3 ] || fail "$out/.slurm/jobs does not list three cases"
  [ "$(job_field "${job}_0" Requeue)" = 1 ] || fail "the array is not requeueable"

  # Requeue the second case once it runs (its first results.h5 is published when it starts).
  wait_for_file "$out/theta60/results.h5" 60
  scontrol requeue "${job}_1"
  echo "requeued ${job}_1 at $(seconds_since "$submitted") s after submission"

  # The reference: the same sweep on this machine, two cases at a time.
  "$cellspread" run "$study" -j 2 --out "$local_out" --quiet

  wait_for_job "$job" 100
  echo "job array $job done $(seconds_since "$submitted") s after submission"
  for task in 0 1 2; do
    [ "$(job_field "${job}_$task" JobState)" = COMPLETED ] ||
      fail "task ${job}_$task: $(scontrol show job -o "${job}_$task")"
  done
  [ "$(job_field "${job}_1" Restarts)" -ge 1 ] || fail "task ${job}_1 was not requeued"
  grep -q "interrupted at step" "$out/theta60.log" || fail "the requeued case did not checkpoint: $(cat "$out/theta60.log")"
  grep -q "resuming from its checkpoint" "$out/theta60.log" ||
    fail "the requeued case did not resume: $(cat "$out/theta60.log")"
  echo "requeued case's log:"
  sed 's/^/  /' "$out/theta60.log"
  for name in theta50 theta60 theta70; do
    compare_results "$local_out/$name/results.h5" "$out/$name/results.h5" || fail "case $name differs from the local run"
  done

  # Complete cases are never submitted again.
  "$cellspread" run "$study" --scheduler slurm --out "$out" | tee "$scratch/resubmit.out"
  grep -q "are complete; nothing submitted" "$scratch/resubmit.out" || fail "complete cases were submitted again"
  "$cellspread" status "$out" | tee "$scratch/status.out"
  [ "$(grep -c -E "^  theta[0-9]+ +complete .*\[slurm ${job}_[0-9] COMPLETED\]" "$scratch/status.out")" -eq 3 ] ||
    fail "status does not list the three cases complete with their SLURM jobs"
}

figures_test() {
  local out="$scratch/figures" failing="$scratch/figures_failing"
  # The quick Fig. 7-9 study to t = 1e-6 s on its coarse mesh: one short run, then plot_fig7.py.
  local submitted
  submitted=$(date +%s.%N)
  "$cellspread" figures --scheduler slurm --only fig7 --set time.t_end=1e-6 --set output.snapshot_interval=0.5e-6 \
    --out "$out" | tee "$scratch/figures.out"
  local run_job draw_job
  run_job=$(sed -n 's/.*fig7_9: 1 run as SLURM job array \([0-9]*\).*/\1/p' "$scratch/figures.out")
  draw_job=$(sed -n 's/.*the drawing as job \([0-9]*\).*/\1/p' "$scratch/figures.out")
  [ -n "$run_job" ] && [ -n "$draw_job" ] || fail "no job ids in the figures' output"
  job_field "$draw_job" Dependency | grep -q "afterok:${run_job}_\*" ||
    fail "the drawing job does not depend on the run: $(job_field "$draw_job" Dependency)"
  wait_for_job "$draw_job" 110
  echo "figures done $(seconds_since "$submitted") s after submission"
  [ "$(job_field "${run_job}_0" JobState)" = COMPLETED ] || fail "run job: $(scontrol show job -o "${run_job}_0")"
  [ "$(job_field "$draw_job" JobState)" = COMPLETED ] ||
    fail "drawing job: $(scontrol show job -o "$draw_job"); $(cat "$out"/.slurm/"${draw_job}"_*.out 2>/dev/null)"
  local run_end draw_start
  run_end=$(date -d "$(job_field "${run_job}_0" EndTime)" +%s)
  draw_start=$(date -d "$(job_field "$draw_job" StartTime)" +%s)
  [ "$draw_start" -ge "$run_end" ] || fail "the drawing started before the run ended"
  compgen -G "$out/figures/*.png" >/dev/null || fail "no figure drawn in $out/figures"
  "$cellspread" status "$out" | tee "$scratch/figures_status.out"
  grep -q -E "^  data/fig7_9 +complete" "$scratch/figures_status.out" || fail "status does not list data/fig7_9 complete"

  # A run that fails (a fixed step far past the critical one, allowed to blow up): the drawing
  # job is cancelled and draws nothing.
  "$cellspread" figures --scheduler slurm --only fig7 --set time.t_end=1e-6 --set time.dt=1e-7 \
    --set time.allow_unstable=true --out "$failing" | tee "$scratch/figures_failing.out"
  run_job=$(sed -n 's/.*fig7_9: 1 run as SLURM job array \([0-9]*\).*/\1/p' "$scratch/figures_failing.out")
  draw_job=$(sed -n 's/.*the drawing as job \([0-9]*\).*/\1/p' "$scratch/figures_failing.out")
  wait_for_job "$draw_job" 60
  [ "$(job_field "${run_job}_0" JobState)" = FAILED ] || fail "the failing run: $(scontrol show job -o "${run_job}_0")"
  [ "$(job_field "$draw_job" JobState)" = CANCELLED ] || fail "the drawing after a failed run: $(scontrol show job -o "$draw_job")"
  ! compgen -G "$failing/figures/*.png" >/dev/null || fail "figures drawn after a failed run"
  "$cellspread" status "$failing" | tee "$scratch/failing_status.out"
  grep -q -E "^  data/fig7_9 +failed " "$scratch/failing_status.out" || fail "status does not list the failed run"
}

case "$mode" in
  sweep) sweep_test ;;
  figures) figures_test ;;
  *) fail "unknown mode $mode" ;;
esac
echo "PASS ($mode) in $(seconds_since "$started") s"
