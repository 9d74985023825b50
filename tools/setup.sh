#!/usr/bin/env bash
# Installs what the tests need on a fresh machine: system packages (if missing), a Python venv in
# .venv with the pinned packages of tools/requirements.txt, and cargo-zigbuild (pinned below) for
# the portable FMU binaries. Safe to run again.
# With --packaging, only what `cargo xtask package-fmu --platforms linux64` needs (tools/run.sh):
# binutils, zig (the `ziglang` package in .venv) and cargo-zigbuild. Without it, also what the
# win64 and darwin64 binaries need: Debian's Rust (rustc-web, cargo-web, rust-web-src: the std
# sources those targets are built from), mingw-w64 and LLVM (llvm-strip, llvm-lipo), and wine64
# to run the win64 binaries in the tests.
set -euo pipefail
cd "$(dirname "$0")/.."

# cargo-zigbuild links the FMU binaries against glibc 2.17's symbol versions (with zig).
CARGO_ZIGBUILD_VERSION=0.24.1

packaging_only=false
case "${1:-}" in
  "") ;;
  --packaging) packaging_only=true ;;
  *) echo "usage: tools/setup.sh [--packaging]" >&2; exit 2 ;;
esac

need_apt=()
$packaging_only || command -v valgrind >/dev/null 2>&1 || need_apt+=(valgrind)
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || need_apt+=(python3-venv)
# objcopy splits the debug info off the packaged binaries.
{ command -v objcopy && command -v strip; } >/dev/null 2>&1 || need_apt+=(binutils)
# The win64 and darwin64 binaries (tools/xtask/src/platforms.rs): Debian's rustc and cargo with
# the std sources, the mingw-w64 linker, LLVM's strip, lipo and install-name-tool.
# tools/run.sh packages linux64 only (--packaging): the cross tools are the tests'.
cross_apt=()
$packaging_only || cross_apt+=(rustc-web cargo-web rust-web-src gcc-mingw-w64-x86-64 llvm)
# Running the win64 binaries in the tests.
$packaging_only || cross_apt+=(wine64 wine)
for pkg in "${cross_apt[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: installing ${need_apt[*]} with apt-get"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
# The requirement lines to check and install: all, or only ziglang with --packaging.
if $packaging_only; then
  mapfile -t reqs < <(grep -E '^ziglang==' tools/requirements.txt)
else
  mapfile -t reqs < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' tools/requirements.txt | grep -v '^$')
fi
if ! .venv/bin/python - "${reqs[@]}" <<'PY' 2>/dev/null
import importlib.metadata as m, sys
for line in sys.argv[1:]:
    name, ver = line.split("==")
    if m.version(name) != ver:
        sys.exit(1)
PY
then
  echo "setup: installing ${reqs[*]} into .venv"
  .venv/bin/pip install -q --disable-pip-version-check "${reqs[@]}"
fi

bin="${CARGO_HOME:-$HOME/.cargo}/bin"
have=$("$bin/cargo-zigbuild" --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$CARGO_ZIGBUILD_VERSION" ]; then
  echo "setup: installing cargo-zigbuild $CARGO_ZIGBUILD_VERSION${have:+ (found $have)} with cargo install (a few minutes)"
  PATH="$bin:$PATH" cargo install --locked --quiet "cargo-zigbuild@$CARGO_ZIGBUILD_VERSION"
fi
echo "setup: ok ($(.venv/bin/python --version), cargo-zigbuild $CARGO_ZIGBUILD_VERSION)"
