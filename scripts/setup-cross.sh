#!/usr/bin/env bash
# The cross toolchain and the emulators of `firmware-sim run --target` (docs/FIRMWARE.md, "On a
# controller"), from Debian's packages: rustc-web, cargo-web and rust-web-src (a second Rust,
# 1.96, with its library source, which -Zbuild-std compiles `core` from for
# thumbv7em-none-eabihf and riscv32imac-unknown-none-elf), qemu-system-arm (netduinoplus2) and
# qemu-system-misc (qemu-system-riscv32). The linker is the Rust toolchain's own rust-lld.
# A no-op when everything is there. Needs root (apt-get); without it exits 3 naming the
# packages. On Debian 12 a QEMU new enough (and one that installs beside the machine's
# qemu-utils from bookworm-backports) comes from bookworm-backports, which is added if missing.
set -euo pipefail
have() {
  [ -x /usr/bin/cargo ] && [ -x /usr/bin/rustc ] \
    && [ -f "$(/usr/bin/rustc --print sysroot)/lib/rustlib/src/rust/library/core/Cargo.toml" ] \
    && command -v qemu-system-arm >/dev/null && command -v qemu-system-riscv32 >/dev/null
}
# The URI of the apt source that serves bookworm's main suite on this machine.
mirror_of_bookworm() {
  local f
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    # deb822 stanzas: the URIs of a stanza whose Suites name bookworm.
    awk 'BEGIN { RS = ""; FS = "\n" }
         { uri = ""; ok = 0
           for (i = 1; i <= NF; i++) {
             if ($i ~ /^URIs:/) { sub(/^URIs:[ \t]*/, "", $i); split($i, u, " "); uri = u[1] }
             if ($i ~ /^Suites:/ && $i ~ /(^|[ \t])bookworm([ \t]|$)/) ok = 1
           }
           if (ok && uri != "") { print uri; exit } }' "$f"
  done | head -1
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$f" ] || continue
    awk '$1 == "deb" && $3 == "bookworm" { print $2; exit }' "$f"
  done | head -1
}

if have; then
  echo "setup-cross: done ($(/usr/bin/rustc --version), $(qemu-system-arm --version | head -1))"
  exit 0
fi
pkgs="rustc-web cargo-web rust-web-src qemu-system-arm qemu-system-misc"
if [ "$(id -u)" != 0 ]; then
  echo "setup-cross: needs root to install the Debian packages $pkgs (run it as root, or: sudo apt-get install $pkgs)" >&2
  exit 3
fi
export DEBIAN_FRONTEND=noninteractive
codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-}")"
target=()
if [ "$codename" = bookworm ]; then
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    # The mirror the machine already uses for bookworm itself (a deb822 URIs line or a
    # one-line `deb URI bookworm ...`), not one of this script's choosing.
    mirror="$(mirror_of_bookworm | head -1)"
    if [ -z "$mirror" ]; then
      echo "setup-cross: no apt source for bookworm found to add bookworm-backports beside; add it, then rerun" >&2
      exit 3
    fi
    printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
      "$mirror" > /etc/apt/sources.list.d/mow-backports.sources
  fi
  target=(-t bookworm-backports)
fi
apt-get update -qq
# rustc-web 1.96 is in bookworm-security; -t only raises backports' priority for QEMU.
apt-get install -y -qq "${target[@]}" $pkgs >/dev/null
have || { echo "setup-cross: installed $pkgs but a tool is still missing" >&2; exit 1; }
echo "setup-cross: installed ($(/usr/bin/rustc --version), $(qemu-system-arm --version | head -1))"
