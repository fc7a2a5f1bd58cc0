#!/usr/bin/env bash
# Sourced by the shell tests: the check counters, the verdict, and the exit codes ctest reads
# (0 pass, 1 fail, 77 SKIP).
#
#   ok MESSAGE / bad MESSAGE         one check passed / failed ("ok: ..." / "FAIL: ...")
#   checks_require_executables EXE... exit 77 unless every EXE is built
#   checks_local_work                WORK=$(mktemp -d), removed on exit with the single-host
#                                    service whose pid the test puts in DAEMON_PID
#   checks_finish NAME [CMD...]      exit 1 with "NAME: N failure(s)" after running CMD (say,
#                                    printing logs) when a check failed; else "NAME: all checks
#                                    passed"
#   checks_wait_until S CMD...       runs CMD every 0.05 s until it succeeds (returns 0) or S
#                                    seconds have passed (returns 1): a test waits for the event
#                                    it needs, and S only catches a hang

FAILURES=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; FAILURES=$((FAILURES + 1)); }

checks_require_executables() {
  local exe
  for exe in "$@"; do
    [[ -x $exe ]] || { echo "SKIP: $exe not built"; exit 77; }
  done
}

checks_local_work() {
  WORK=$(mktemp -d)
  DAEMON_PID=""
  trap '[[ -n $DAEMON_PID ]] && kill -KILL "$DAEMON_PID" 2>/dev/null; rm -rf "$WORK"' EXIT
}

checks_wait_until() {
  local end=$((SECONDS + $1))
  shift
  until "$@"; do
    ((SECONDS < end)) || return 1
    sleep 0.05
  done
}

checks_finish() {
  local name=$1
  shift
  if ((FAILURES > 0)); then
    (($# > 0)) && "$@"
    echo "$name: $FAILURES failure(s)"
    exit 1
  fi
  echo "$name: all checks passed"
}
