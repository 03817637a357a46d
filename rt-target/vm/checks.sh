# Sourced by selftest.sh and test-rt.sh: the harness's paths, a timer, and the check that runs
# one VM and matches its output. The sourcing script sets `tag` (its name in the output lines)
# and calls `fresh_out NAME` before its checks and `summary` last.
# shellcheck shell=bash

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
cache=${VM_CACHE_DIR:-$repo/target/vm-cache}
export VM_CACHE_DIR=$cache
run="$here/run-in-vm.sh"
passed=0
failed=0

now() { date +%s.%N; }
since() { awk -v s="$1" -v e="$(now)" 'BEGIN { printf "%.1f", e - s }'; }

# fresh_out NAME: an empty folder for the logs, $out.
fresh_out() {
  out="$cache/$1"
  rm -rf "$out"
  mkdir -p "$out"
}

# vm_check NAME WANT_STATUS 'PATTERN...' -- RUN-IN-VM ARGS...
# Passes when run-in-vm.sh exits with WANT_STATUS and its output (stdout and stderr) has a line
# matching each extended regular expression in PATTERN... (one per line). Returns 1 on a fail.
vm_check() {
  local name=$1 want=$2 patterns=$3 status log t took pattern missing=
  shift 4
  log="$out/$name.log"
  t=$(now)
  set +e
  "$run" "$@" >"$log" 2>&1
  status=$?
  set -e
  took=$(since "$t")
  while IFS= read -r pattern; do
    [ -z "$pattern" ] || grep -Eq -- "$pattern" "$log" || missing="$missing [$pattern]"
  done <<<"$patterns"
  if [ "$status" = "$want" ] && [ -z "$missing" ]; then
    echo "$tag: ok   $name (exit $status, $took s)"
    passed=$((passed + 1))
    return 0
  fi
  echo "$tag: FAIL $name: exit $status (want $want), missing lines:${missing:- none} ($took s)"
  sed 's/^/  | /' "$log" | tail -80
  failed=$((failed + 1))
  return 1
}

# summary: the last line, and the exit status (0 only when every check passed).
summary() {
  echo "$passed passed, $failed failed"
  [ "$failed" = 0 ]
}
