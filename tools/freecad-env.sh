# Sourced by the tools: where FreeCAD lives and how to run a command in its Python.
# shellcheck shell=bash
FREECAD_CONE_CACHE=${FREECAD_CONE_CACHE:-$HOME/.cache/freecad-cone}
FREECAD_CONE_ROOT=${FREECAD_CONE_ROOT:-$FREECAD_CONE_CACHE/trixie}
# Inside the root FreeCAD gets a home of its own, so the host's is never touched.
FREECAD_CONE_HOME=/var/lib/freecad-cone-home

# True when a native freecadcmd >= 1.0 is on PATH (and FREECAD_CONE_FORCE_ROOT is not set).
fc_native_ok() {
    [ -z "${FREECAD_CONE_FORCE_ROOT:-}" ] || return 1
    command -v freecadcmd >/dev/null 2>&1 || return 1
    local v
    v=$(freecadcmd --version 2>/dev/null | grep -oE '[0-9]+\.[0-9]+' | head -1)
    [ -n "$v" ] && [ "${v%%.*}" -ge 1 ]
}

# True when FreeCAD can run: natively or in a provisioned root.
fc_available() {
    fc_native_ok || [ -f "$FREECAD_CONE_ROOT/.stamp-pip" ]
}

# Mounts that older versions of these tools left on the host (a bind of a since-deleted clone
# would hide the new one). Cheap when there are none.
fc_umount_all() {
    local r=$FREECAD_CONE_ROOT
    [ -d "$r" ] || return 0
    # deepest first
    awk -v r="$r" '$2 == r || index($2, r "/") == 1 {print $2}' /proc/mounts | sort -r |
        while read -r m; do umount -l "$m" 2>/dev/null || true; done
}

# fc_chroot DIR... -- CMD...: run CMD in the root, in a private mount namespace where /proc,
# /sys, /dev and each DIR are bound at their own paths. Nothing is mounted on the host, so no
# bind can outlive its run or point at a deleted folder.
FC_TOOLS=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
fc_chroot() {
    fc_umount_all
    unshare --mount --propagation private "$FC_TOOLS/fc-enter" "$FREECAD_CONE_ROOT" "$@"
}

# fc_run CMD ARGS...: run CMD (freecadcmd, freecad, python3, xvfb-run ...) with FreeCAD's
# Python, natively or inside the root. Directories in FC_SHARE (colon separated), the
# current directory and the parent of every path-like argument are shared with the root.
fc_run() {
    if fc_native_ok; then
        "$@"
        return
    fi
    if ! fc_available; then
        echo "freecad-cone: FreeCAD 1.0 is not provisioned; run 'make provision' (or tools/provision-freecad.sh)" >&2
        return 2
    fi
    local -a share=(/tmp "$PWD")
    local IFS_save=$IFS d a
    IFS=:
    for d in ${FC_SHARE:-}; do share+=("$d"); done
    IFS=$IFS_save
    for a in "$@"; do
        case "$a" in
            --*=*) a=${a#*=} ;;
        esac
        case "$a" in
            /*) share+=("$(dirname "$a")") ;;
        esac
    done
    mkdir -p "$FREECAD_CONE_ROOT$FREECAD_CONE_HOME"
    local -a pass=()
    local name
    for name in $(compgen -e); do
        case "$name" in
            FREECAD_CONE_*|FC_*|PYTHONPATH|PYTEST_ADDOPTS|QT_QPA_PLATFORM) pass+=("$name=${!name}") ;;
        esac
    done
    fc_chroot "${share[@]}" -- /usr/bin/env -i \
        HOME="$FREECAD_CONE_HOME" PATH=/usr/local/bin:/usr/bin:/bin \
        LANG=C.UTF-8 LC_ALL=C.UTF-8 TERM="${TERM:-dumb}" "${pass[@]}" \
        /bin/sh -c 'cd "$0" 2>/dev/null || cd /; exec "$@"' "$PWD" "$@"
}
