#!/usr/bin/env bash
# Runs a command in a memory control group with a hard limit, as a container or a batch job
# would run it (docs/scale.md, "A memory budget"): the page cache is dropped first, then the
# command runs under /usr/bin/time -v; the script prints its exit status (137: killed for memory),
# its wall time and the group's peak usage. Needs root and cgroup v1's memory controller or
# cgroup v2.
# usage: scripts/in_memory_limit.sh LIMIT_BYTES TIME_LOG COMMAND [ARGS...]
# e.g.   scripts/in_memory_limit.sh 1500000000 run.time facegen train d12 -o m.facegen --json > run.json
set -euo pipefail
limit=$1 time_log=$2
shift 2
if [ -d /sys/fs/cgroup/memory ]; then
  group=/sys/fs/cgroup/memory/facegen-limit
  mkdir -p "$group"
  echo "$limit" > "$group/memory.limit_in_bytes"
  echo 0 > "$group/memory.max_usage_in_bytes"
  peak() { cat "$group/memory.max_usage_in_bytes"; }
else
  group=/sys/fs/cgroup/facegen-limit
  mkdir -p "$group"
  echo "$limit" > "$group/memory.max"
  echo 0 > "$group/memory.swap.max" 2>/dev/null || true
  peak() { cat "$group/memory.peak" 2>/dev/null || echo "unknown"; }
fi
sync
echo 3 > /proc/sys/vm/drop_caches
start=$(date +%s.%N)
rc=0
bash -c 'echo $$ > "$0/cgroup.procs"; exec /usr/bin/time -v "$@"' "$group" "$@" 2> "$time_log" || rc=$?
echo "exit $rc, wall $(echo "$(date +%s.%N) - $start" | bc) s, group peak $(peak) bytes (limit $limit), $(grep 'Maximum resident' "$time_log" | tr -d '\t')" >&2
exit "$rc"
