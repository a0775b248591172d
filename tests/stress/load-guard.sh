#!/usr/bin/env bash
# Keeps the machine loaded while the stress runs go (tests/stress/run-under-load.sh with 0 busy
# loops of its own), without wasting cores that other heavy work already loads: every 10 s it
# appends the time and the load average to LOG, and when the 1-minute load is below MIN it
# runs one busy loop for the next 10 s.
#
#   tests/stress/load-guard.sh LOG [MIN]          (default MIN: the number of cores)
set -u
log=$1
min=${2:-$(nproc)}
while true; do
  read -r one five fifteen _ </proc/loadavg
  busy=0
  if awk -v l="$one" -v m="$min" 'BEGIN { exit !(l < m) }'; then
    busy=1
    timeout 10 python3 -c 'while True: pass' &
  fi
  echo "$(date -u +%FT%TZ) load $one $five $fifteen guard $busy" >>"$log"
  sleep 10
done
