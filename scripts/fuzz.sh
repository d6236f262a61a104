#!/usr/bin/env bash
# Runs each libFuzzer target for a bounded time over a copy of its seed corpus (fuzz/corpus/NAME;
# the repository's seeds are not modified). Crashes land in BUILD/fuzz-artifacts/; a found crash
# fails the run — keep it as a regression file under tests/data/hostile/.
# usage: scripts/fuzz.sh BUILD SECONDS [TARGET...]
set -euo pipefail
build=$1 seconds=$2
shift 2
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(model image csv)
src=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$build/fuzz-artifacts"
status=0
for t in "${targets[@]}"; do
  work="$build/fuzz-corpus/$t"
  mkdir -p "$work"
  echo "fuzz_$t: ${seconds}s over $(ls "$src/fuzz/corpus/$t" | wc -l) seeds" >&2
  if ! "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=262144 \
       -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/${t}-" "$work" "$src/fuzz/corpus/$t" \
       >"$build/fuzz-$t.log" 2>&1; then
    echo "fuzz_$t: FAILED — see $build/fuzz-$t.log and $build/fuzz-artifacts/" >&2
    tail -40 "$build/fuzz-$t.log" >&2
    status=1
    continue
  fi
  grep -E "stat::number_of_executed_units|cov:" "$build/fuzz-$t.log" | tail -2 >&2
done
exit $status
