#!/usr/bin/env bash
# make test: lint, then the test tiers; each prints its own pass/fail count, then a summary.
set -u
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
. tools/freecad-env.sh
py=$(tools/provision-engine.sh) || exit 1
tools/provision-freecad.sh >/dev/null || exit 1
mkdir -p artifacts
export FREECAD_CONE_REPO=$repo FC_SHARE=$repo FREECAD_CONE_ARTIFACTS=$repo/artifacts
summary=()
status=0
only=""
[ "${1:-}" = "--only" ] && only=${2:-}

count() {  # last pytest summary line of a log
    grep -E '(passed|failed|error|no tests ran)' "$1" | tail -1 | sed 's/=//g; s/^ *//; s/ *$//'
}

# Each tier gets a time limit, so a hung FreeCAD (a GUI waiting on a dialog) fails the run
# instead of outliving CI's 90 minutes. timeout kills the tier's whole process group.
tier() {  # tier NAME LOG SECONDS CMD...
    local name=$1 log=$2 limit=$3 rc
    shift 3
    [ -z "$only" ] || [ "$only" = "$name" ] || return 0
    echo "== tier: $name"
    if [ "$(type -t "$1")" = function ]; then  # a function sets its own limit
        "$@" 2>&1 | tee "$log"
    else
        timeout -k 30 "$limit" "$@" 2>&1 | tee "$log"
    fi
    rc=${PIPESTATUS[0]}
    local c
    c=$(count "$log")
    [ "$rc" != 124 ] && [ "$rc" != 137 ] || c="TIMED OUT after $limit s${c:+ ($c)}"
    [ -n "$c" ] || c="no result (exit $rc)"
    echo "== $name: $c"
    summary+=("$(printf '%-8s %s' "$name" "$c")")
    [ "$rc" = 0 ] || status=1
}

if [ -z "$only" ] || [ "$only" = lint ]; then
    echo "== lint: ruff"
    if "$(dirname "$py")/ruff" check . ; then summary+=("lint     ruff: clean"); else summary+=("lint     ruff: FAILED"); status=1; fi
fi

tier engine artifacts/test-engine.log 2400 "$py" -m pytest -q -p no:cacheprovider tests/engine
tier freecad artifacts/test-freecad.log 1200 env FREECAD_CONE_PYTEST_ARGS='["-q","tests/freecad"]' \
    tools/fcpy tools/fc_pytest.py
tier cli artifacts/test-cli.log 1200 "$py" -m pytest -q -p no:cacheprovider tests/cli
gui() {
    FREECAD_CONE_PYTEST_ARGS='["-q","tests/gui"]' FREECAD_CONE_PYTEST_LOG=$repo/artifacts/gui-pytest.log \
        timeout -k 30 900 tools/fcrun xvfb-run -a -s "-screen 0 1600x1000x24" freecad -M "$repo" "$repo/tools/fc_pytest.py" \
        >artifacts/gui-freecad.log 2>&1
    local rc=$?
    cat artifacts/gui-pytest.log 2>/dev/null
    [ "$rc" != 124 ] && [ "$rc" != 137 ] || echo "gui: TIMED OUT after 900 s (FreeCAD's output: artifacts/gui-freecad.log)"
    return $rc
}
tier gui artifacts/test-gui.log 900 gui

echo
echo "== summary"
printf '%s\n' "${summary[@]}"
[ "$status" = 0 ] && echo "ALL TIERS PASSED" || echo "SOME TIERS FAILED"
exit $status
