#!/usr/bin/env bash
# Installs what the tests need on a fresh machine: system packages (if missing) and a Python venv
# in .venv with the pinned packages of tools/requirements.txt. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v valgrind >/dev/null 2>&1 || need_apt+=(valgrind)
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || need_apt+=(python3-venv)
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
if ! .venv/bin/python - <<'PY' 2>/dev/null
import importlib.metadata as m, re, sys
for line in open("tools/requirements.txt"):
    line = line.split("#")[0].strip()
    if not line:
        continue
    name, ver = line.split("==")
    if m.version(name) != ver:
        sys.exit(1)
PY
then
  echo "setup: installing tools/requirements.txt into .venv"
  .venv/bin/pip install -q --disable-pip-version-check -r tools/requirements.txt
fi
echo "setup: ok ($(.venv/bin/python --version))"
