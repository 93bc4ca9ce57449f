#!/usr/bin/env bash
# Best-of-rounds wall time of `examples/profile` binaries, interleaved (the machine is shared:
# the minimum of several alternating rounds is the least disturbed).
#
#   benches/best_of.sh ROUNDS CASE REPEATS 'ENV=VALUE BINARY' ['ENV=VALUE BINARY' ...]
#
# e.g. benches/best_of.sh 10 moments 30 'X=1 old/profile' 'CABLERS_OUTPUT=1 target/profiling/examples/profile'
# Each entry is run as `env ENTRY CASE REPEATS` (an ENV=VALUE first, `X=1` for none); prints the
# best milliseconds per repeat of each.
set -euo pipefail
rounds=$1 case=$2 repeats=$3
shift 3
declare -A best
for _ in $(seq "$rounds"); do
  for entry in "$@"; do
    # shellcheck disable=SC2086 # the entry is split into its assignments and binary on purpose
    ms=$(env $entry "$case" "$repeats" | awk '{print $2}')
    if [[ -z "${best[$entry]:-}" ]] || awk "BEGIN { exit !($ms < ${best[$entry]}) }"; then
      best[$entry]=$ms
    fi
  done
done
for entry in "$@"; do
  echo "${best[$entry]} ms  $entry"
done
