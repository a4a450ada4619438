#!/usr/bin/env bash
# A clean Debian 12 root for the package test (tests/python/test_debian_package.py),
# debootstrapped once from the Debian registry and cached outside the repo:
#   bash scripts/debian_root.sh [DIR]      (default /var/cache/softarm/debian12-root)
# Prints DIR. The test copies it, so the cache stays clean. minbase + the
# apt lists; systemd is not in it (a package must not need it to install).
set -euo pipefail
ROOT=${1:-${SOFTARM_DEBIAN_ROOT:-/var/cache/softarm/debian12-root}}
MIRROR=${SOFTARM_DEBIAN_MIRROR:-http://deb.debian.org/debian}
if [ ! -e "$ROOT/.softarm-ready" ]; then
  rm -rf "$ROOT.partial"
  mkdir -p "$(dirname "$ROOT")"
  debootstrap --variant=minbase bookworm "$ROOT.partial" "$MIRROR" >&2
  cp /etc/resolv.conf "$ROOT.partial/etc/resolv.conf"
  chroot "$ROOT.partial" apt-get update -qq >&2
  chroot "$ROOT.partial" apt-get clean >&2        # a smaller cache to copy
  touch "$ROOT.partial/.softarm-ready"
  rm -rf "$ROOT"
  mv "$ROOT.partial" "$ROOT"
fi
echo "$ROOT"
