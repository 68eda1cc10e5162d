#!/usr/bin/env bash
# Create .venv with everything the project needs; safe to run again.
# On a fresh Debian 12 it installs the Debian packages that a Python venv needs first.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PY=${PYTHON:-python3}

need_apt=()
command -v "$PY" >/dev/null 2>&1 || need_apt+=(python3)
if command -v "$PY" >/dev/null 2>&1 && ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
  need_apt+=(python3-venv)
fi
# evdev builds a C extension: a compiler, the Python headers and linux/input.h.
command -v gcc >/dev/null 2>&1 || need_apt+=(gcc)
if command -v "$PY" >/dev/null 2>&1 && ! "$PY" -c 'import os, sysconfig; assert os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))' >/dev/null 2>&1; then
  need_apt+=(python3-dev)
fi
[ -f /usr/include/linux/input.h ] || need_apt+=(linux-libc-dev)
# The Phidget22 native library needs libusb.
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so' || need_apt+=(libusb-1.0-0)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "bootstrap: installing Debian packages: ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q "${need_apt[@]}"
fi

"$PY" - <<'PYEOF'
import sys
if sys.version_info[:2] != (3, 11):
    sys.exit(f"bootstrap: Python 3.11 is required (the ros-jazzy wheels are built for it); found {sys.version.split()[0]}")
PYEOF

stamp="$VENV/.installed"
inputs=(requirements.txt src/*/setup.py)
if [ -f "$stamp" ] && [ -z "$(find "${inputs[@]}" -newer "$stamp" 2>/dev/null)" ]; then
  exit 0
fi
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
log="$VENV/pip-install.log"
pip_quiet() {  # run pip; show its log only when it fails
  if ! "$VENV/bin/python" -m pip "$@" >>"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "bootstrap: pip $* failed (full log: $log)" >&2
    exit 1
  fi
}
: >"$log"
echo "bootstrap: installing pinned packages into $VENV (log: $log)"
pip_quiet install -q --upgrade pip
pip_quiet install -q -r requirements.txt
pkgs=()
for d in src/*/; do [ -f "$d/setup.py" ] && pkgs+=(-e "$d"); done
pip_quiet install -q --no-deps "${pkgs[@]}"
touch "$stamp"
echo "bootstrap: $VENV ready"
