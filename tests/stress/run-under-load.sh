#!/usr/bin/env bash
# Runs the README's test command (`make test`) several times in a row while another CPU-heavy
# process runs, to show that no test depends on an idle machine (issue 13: "the suite passes 5
# times in a row while another CPU-heavy process runs").
#
#   tests/stress/run-under-load.sh [RUNS] [LOAD_PROCESSES]      (defaults: 5 runs, 1 process)
#
# The load is LOAD_PROCESSES busy loops (each one core's worth of work, at the suite's own
# priority), started before the first run and stopped after the last. Every run's exit status,
# duration and the load average are appended to tests/stress/last-run.log; the script stops at
# the first failing run and exits with its status.
set -uo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-5}
procs=${2:-1}
log=tests/stress/last-run.log

hogs=()
for _ in $(seq "$procs"); do
  python3 -c 'while True: pass' &
  hogs+=($!)
done
trap 'kill "${hogs[@]}" 2>/dev/null' EXIT

{
  echo "# $(date -u +%FT%TZ) commit $(git rev-parse --short HEAD), $(nproc) cores," \
       "$procs busy-loop process(es), $runs runs of make test"
} >>"$log"
for i in $(seq "$runs"); do
  start=$(date +%s)
  make test >"tests/stress/run-$i.out" 2>&1
  status=$?
  end=$(date +%s)
  summary=$(grep -E '^[0-9]+ (passed|failed)|passed|failed' "tests/stress/run-$i.out" | tail -1)
  echo "run $i: exit $status, $((end - start)) s, load $(cut -d' ' -f1-3 /proc/loadavg), $summary" \
    | tee -a "$log"
  if [ "$status" -ne 0 ]; then
    exit "$status"
  fi
done
echo "all $runs runs passed" | tee -a "$log"
