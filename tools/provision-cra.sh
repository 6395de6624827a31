#!/usr/bin/env bash
# The compas_cra environment for bench/bench_compas_cra.py: a virtualenv of its own
# (~/.cache/freecad-cone/venv-cra, FREECAD_CONE_CRA_VENV), so the engine venv stays as
# tools/requirements-engine.txt says. compas-cra 0.8.0's Linux wheel links IPOPT 3.14 and
# MUMPS into compas_cra._native, so its RBE solver needs no pyomo and no ipopt executable.
# Idempotent: rebuilt only when the pinned packages, this script or the host Python change.
# Prints the venv's python on its last line.
set -euo pipefail
packages=(compas-cra==0.8.0)
cache=${FREECAD_CONE_CACHE:-$HOME/.cache/freecad-cone}
venv=${FREECAD_CONE_CRA_VENV:-$cache/venv-cra}
mkdir -p "$cache"
exec 9>"$cache/.cra.lock"
flock 9
key=$( (printf '%s\n' "${packages[@]}"; cat "$0"; python3 --version) | sha256sum | cut -c1-16)
if [ ! -f "$venv/.stamp-$key" ]; then
    echo "[provision-cra] building $venv" >&2
    rm -rf "$venv"
    mkdir -p "$(dirname "$venv")"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q --upgrade pip >&2
    "$venv/bin/pip" install -q "${packages[@]}" >&2
    # fails here, not in the benchmark, when the wheel has no compiled solver (e.g. an sdist build)
    "$venv/bin/python" -c "from compas_cra._native import IPOPT_VERSION; print('[provision-cra] IPOPT', IPOPT_VERSION)" >&2
    touch "$venv/.stamp-$key"
fi
echo "$venv/bin/python"
