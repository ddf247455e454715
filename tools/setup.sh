#!/usr/bin/env bash
# Set up lander_rt on a fresh machine: system packages, a virtual environment,
# and the package itself (pip install ., which compiles the C core with cffi).
#
#   tools/setup.sh          what the main job needs: both sides (pip install '.[sim]')
#   tools/setup.sh --test   also the test dependencies and the flight cross toolchain
#
# Idempotent. System packages are installed with apt-get when missing (as root,
# or through sudo); anything that cannot be installed stops the script loudly.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

want_test=0
[[ "${1:-}" == "--test" ]] && want_test=1

apt_packages=(gcc make)
if (( want_test )); then
  # Cross build for the flight computer (Cortex-M7); newlib provides math.h/libm.
  apt_packages+=(gcc-arm-none-eabi libnewlib-arm-none-eabi binutils)
  # The emulated flight computer (an MPS2 AN500 board: a Cortex-M7 with the DP FPU): tools/target_check.py.
  apt_packages+=(qemu-system-arm)
  # MISRA C:2012 on the core: cppcheck and its MISRA addon (tools/misra_check.py).
  apt_packages+=(cppcheck)
fi

missing=()
for pkg in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if (( ${#missing[@]} )); then
  echo "setup: installing system packages: ${missing[*]}"
  if [[ $(id -u) -eq 0 ]]; then SUDO=(); elif command -v sudo >/dev/null; then SUDO=(sudo); else
    echo "setup: need root (or sudo) to apt-get install ${missing[*]}" >&2; exit 1; fi
  "${SUDO[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

PYTHON=${PYTHON:-python3}
if [[ ! -x .venv/bin/python ]]; then
  echo "setup: creating .venv with $($PYTHON --version)"
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
extras="[sim]"
(( want_test )) && extras="[sim,test]"
echo "setup: pip install .${extras} (compiles the C core)"
.venv/bin/python -m pip install -q ".${extras}"
