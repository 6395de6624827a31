#!/usr/bin/env bash
# Provide FreeCAD >= 1.0 for the FreeCAD and GUI test tiers and for bin/freecad-cone.
#
# 1. A native `freecadcmd` >= 1.0 on PATH is used as it is (nothing is installed).
# 2. Otherwise a Debian 13 (trixie) root is built outside the repo with debootstrap, holding
#    FreeCAD 1.0, numpy/scipy/networkx/pytest from Debian, osqp and cadquery from PyPI, and
#    Xvfb. Location: $FREECAD_CONE_ROOT (default ~/.cache/freecad-cone/trixie).
#
# Idempotent: each stage leaves a stamp file. Nothing stays mounted on the host: every run in
# the root gets its own mount namespace (tools/fc-enter).
# Prints the mode ("native" or "chroot:<root>") on its last line.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=tools/freecad-env.sh
. "$here/freecad-env.sh"

if fc_native_ok; then
    echo "native"
    exit 0
fi

root=$FREECAD_CONE_ROOT
mkdir -p "$(dirname "$root")"
exec 9>"$(dirname "$root")/.freecad.lock"
flock 9  # one build at a time
log() { echo "[provision-freecad] $*" >&2; }

mirror=$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
mirror=${mirror:-http://deb.debian.org/debian}

if [ ! -f "$root/.stamp-debootstrap" ]; then
    if ! command -v debootstrap >/dev/null; then
        log "installing debootstrap on the host"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null \
            || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null; }
    fi
    fc_umount_all
    rm -rf --one-file-system "$root"
    log "debootstrap trixie into $root from $mirror"
    debootstrap --variant=minbase trixie "$root" "$mirror" >"$(dirname "$root")/debootstrap.log" 2>&1 \
        || { tail -20 "$(dirname "$root")/debootstrap.log" >&2; exit 1; }
    touch "$root/.stamp-debootstrap"
fi

fc_umount_all
cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/ca-certificates.crt" 2>/dev/null \
    || { mkdir -p "$root/etc/ssl/certs"; cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/"; }
cp /etc/resolv.conf "$root/etc/resolv.conf" 2>/dev/null || true

# libglu1-mesa, libxcursor1, libxinerama1, libxft2: what the gmsh wheel (rigidity meshing) loads
apt_pkgs="freecad-python3 python3-numpy python3-scipy python3-networkx python3-pip python3-pytest
          xvfb xauth ca-certificates libglu1-mesa libxcursor1 libxinerama1 libxft2"
apt_stamp="$root/.stamp-apt-$(echo $apt_pkgs | sha256sum | cut -c1-12)"
if [ ! -f "$apt_stamp" ]; then
    log "apt-get install FreeCAD 1.0 and Python packages in the root"
    fc_chroot -- /usr/bin/env DEBIAN_FRONTEND=noninteractive bash -c \
        "apt-get update -qq && apt-get install -y -qq --no-install-recommends $(echo $apt_pkgs)" \
        >"$(dirname "$root")/apt.log" 2>&1 || { tail -30 "$(dirname "$root")/apt.log" >&2; exit 1; }
    cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/ca-certificates.crt"
    touch "$apt_stamp" "$root/.stamp-apt"
fi

pip_pkgs="osqp cadquery gmsh threadpoolctl"
pip_stamp="$root/.stamp-pip-$(echo "$pip_pkgs" | sha256sum | cut -c1-12)"
if [ ! -f "$pip_stamp" ]; then
    log "pip install $pip_pkgs in the root"
    fc_chroot -- /usr/bin/env PIP_CERT=/etc/ssl/certs/ca-certificates.crt \
        pip install -q --break-system-packages $pip_pkgs \
        >"$(dirname "$root")/pip.log" 2>&1 || { tail -30 "$(dirname "$root")/pip.log" >&2; exit 1; }
    touch "$pip_stamp" "$root/.stamp-pip"
fi

version=$(fc_chroot -- /usr/bin/freecadcmd --version 2>/dev/null | head -1 || true)
log "FreeCAD in root: $version"
echo "chroot:$root"
