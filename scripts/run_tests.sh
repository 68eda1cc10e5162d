#!/usr/bin/env bash
# The whole test suite: ruff, then pytest (unit, colcon build, DDS graph, bag and CLI tests).
# Every run gets its own ROS_DOMAIN_ID and stays on localhost.
set -uo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
case "$VENV" in /*) ;; *) VENV="$PWD/$VENV" ;; esac  # relative to the repository, or absolute
export PATH="$VENV/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( (RANDOM % 60) + 1 ))}
export PYTHONUNBUFFERED=1
export MPLBACKEND=Agg
echo "run_tests: ROS_DOMAIN_ID=$ROS_DOMAIN_ID"

echo "== ruff"
"$VENV/bin/ruff" check . || exit 1
"$VENV/bin/ruff" format --check . || exit 1

echo "== pytest"
"$VENV/bin/python" -m pytest "$@"
rc=$?
if [ $rc -eq 5 ]; then
  echo "run_tests: pytest collected no tests; that is a failure" >&2
  exit 1
fi
exit $rc
