#!/usr/bin/env bash
# Installs the Debian package into a clean Debian bookworm root and runs it there: apt resolves
# its Depends from the Debian mirror alone (nothing of the build machine is visible), then
# `stevedore demo`, and `stevedored` from the packaged cell configuration answering the health
# check, GetStatus (the package's version) and one Trigger through the packaged Python client.
#   tools/clean-root-test.sh [PACKAGE.deb]   default: build the package (tools/make-deb.sh)
# Needs root (debootstrap, chroot, mount) and the Debian mirror (MIRROR, default
# deb.debian.org). The root starts as `debootstrap --variant=minbase bookworm`; that result is
# kept as a tarball in CACHE (default ~/.cache/stevedore/clean-root; delete it to bootstrap
# again) with the .debs apt downloads, so a second run only unpacks and installs. Each run
# unpacks a fresh copy and removes it afterwards. Timings: docs/install.md.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
mirror=${MIRROR:-http://deb.debian.org/debian}
cache=${CACHE:-$HOME/.cache/stevedore/clean-root}
suite=bookworm
t0=$(date +%s)
phase() { echo "clean-root: $1 ($(($(date +%s) - t0)) s)"; }
die() { echo "clean-root: $1" >&2; exit "${2:-1}"; }

[ "$(id -u)" -eq 0 ] || die "needs root (debootstrap, chroot and mount)" 2
command -v debootstrap >/dev/null || die "debootstrap not installed (deploy/setup.sh --deps)" 2
if [ $# -gt 1 ] || [[ "${1:-}" == -* ]]; then die "usage: tools/clean-root-test.sh [PACKAGE.deb]" 2; fi
deb=${1:-}
if [ -z "$deb" ]; then
  deb=$("$here/tools/make-deb.sh" | tail -n 1)
  phase "package built: $deb"
fi
[ -f "$deb" ] || die "$deb: no such package" 2
version=$(dpkg-deb -f "$deb" Version)

mkdir -p "$cache/archives/partial"
base="$cache/$suite-minbase.tar"
if [ ! -f "$base" ]; then
  fresh=$(mktemp -d "$cache/bootstrap.XXXXXX")
  debootstrap --variant=minbase "$suite" "$fresh" "$mirror" >"$cache/debootstrap.log" 2>&1 ||
    die "debootstrap failed; see $cache/debootstrap.log"
  # Numeric owners: the root's users (_apt, ...) are not the host's.
  tar --numeric-owner -C "$fresh" -cf "$base.tmp" . && mv "$base.tmp" "$base" && rm -rf "$fresh"
  phase "bootstrapped $suite minbase"
fi

root=$(mktemp -d /tmp/stevedore-clean-root.XXXXXX)
daemon=
cleanup() {
  local rc=$?
  set +e
  [ -n "$daemon" ] && kill "$daemon" 2>/dev/null && wait "$daemon" 2>/dev/null
  for m in "$root/var/cache/apt/archives" "$root/proc" "$root/dev"; do
    mountpoint -q "$m" && umount "$m"
  done
  rm -rf --one-file-system "$root"
  exit "$rc"
}
trap cleanup EXIT
tar --numeric-owner -C "$root" -xf "$base"
chmod 0755 "$root"  # after tar, which gives it the bootstrap directory's 0700: apt drops to _apt
mount -t proc proc "$root/proc"
mount --bind /dev "$root/dev"
mount --bind "$cache/archives" "$root/var/cache/apt/archives"
cp /etc/resolv.conf "$root/etc/resolv.conf"
cp "$deb" "$root/tmp/stevedore.deb"
in_root() { chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root "$@"; }
phase "clean root unpacked in $root"

in_root apt-get update -qq
in_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
  /tmp/stevedore.deb >"$root/apt.log" 2>&1 || { cat "$root/apt.log"; die "apt-get install failed"; }
dev=$(in_root dpkg-query -W -f '${Package}\n' | grep -e '-dev$' || true)
[ -z "$dev" ] || die "installing the package pulled in -dev packages: $dev"
phase "installed stevedore $version and $(in_root dpkg-query -W -f '.\n' | wc -l) packages"

[ "$(in_root stevedore --version)" = "stevedore $version" ] ||
  die "stevedore --version: $(in_root stevedore --version), the package is $version"
in_root stevedore demo --out /tmp/demo >"$root/demo.txt" ||
  { cat "$root/demo.txt"; die "stevedore demo failed"; }
grep -q "cartons found at IoU" "$root/demo.txt" || die "stevedore demo printed no score"
[ -s "$root/tmp/demo/detection/boxes.png" ] || die "stevedore demo wrote no boxes.png"
phase "stevedore demo: $(grep "cartons found" "$root/demo.txt" | cut -d';' -f1)"

# Port 0: any free port (CI runs other servers); the daemon logs the port it bound.
# exec: $! is the daemon itself (chroot and env exec too), which the SIGTERM below must reach.
(exec chroot "$root" /usr/bin/env -i PATH=/usr/bin:/bin stevedored --config /etc/stevedore/cell.yaml \
  --listen 127.0.0.1:0 2>"$root/daemon.log") &
daemon=$!
port=
for _ in $(seq 300); do
  port=$(sed -n 's/.*"event":"listening".*"port":\([0-9]*\).*/\1/p' "$root/daemon.log")
  [ -n "$port" ] && break
  kill -0 "$daemon" 2>/dev/null || { cat "$root/daemon.log"; die "stevedored exited at start"; }
  sleep 0.1
done
[ -n "$port" ] || { cat "$root/daemon.log"; die "stevedored logged no port within 30 s"; }
client() { in_root stevedore-client --connect "127.0.0.1:$port" "$@"; }
[ "$(client --wait 30 health)" = SERVING ] || die "stevedored is not SERVING"
status=$(client status)
grep -q "\"version\": \"$version\"" <<<"$status" || die "GetStatus has not version $version: $status"
boxes=$(client trigger | grep -c '"width_m"' || true)
[ "$boxes" -gt 0 ] || die "Trigger found no boxes"
kill -TERM "$daemon"
wait "$daemon" || die "stevedored exited $? on SIGTERM"
daemon=
grep -q '"event":"stopped"' "$root/daemon.log" || die "stevedored did not log its clean stop"
phase "stevedored: SERVING, GetStatus version $version, Trigger $boxes boxes, clean stop"
echo "clean-root: ok, $(($(date +%s) - t0)) s"
