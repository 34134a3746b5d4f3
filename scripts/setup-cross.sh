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
    printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
      > /etc/apt/sources.list.d/mow-backports.sources
  fi
  target=(-t bookworm-backports)
fi
apt-get update -qq
# rustc-web 1.96 is in bookworm-security; -t only raises backports' priority for QEMU.
apt-get install -y -qq "${target[@]}" $pkgs >/dev/null
have || { echo "setup-cross: installed $pkgs but a tool is still missing" >&2; exit 1; }
echo "setup-cross: installed ($(/usr/bin/rustc --version), $(qemu-system-arm --version | head -1))"
