#!/usr/bin/env bash
# Sets up everything palmpick needs from a fresh clone: system packages (only those missing, saying why),
# then a local virtual environment in .venv with the package and all its extras.
# Re-running is cheap: it reuses .venv and skips what is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
export UV_PYTHON_DOWNLOADS=never

# Debian packages and why palmpick needs each one.
declare -A WHY=(
  [cmake]="builds the firmware core, its emulator and its tests"
  [g++]="compiles the firmware core for the host (emulator, tests)"
  [libgtest-dev]="GoogleTest for the firmware unit tests"
  [clang]="libFuzzer with ASan/UBSan for the firmware fuzz targets"
  [libclang-rt-14-dev]="the libFuzzer, ASan and UBSan runtimes clang links the fuzz targets with"
  [gcc-arm-none-eabi]="cross-compiles the firmware core for the OpenCM 9.04's Cortex-M3"
  [libnewlib-arm-none-eabi]="the C library for the Cortex-M3 cross build"
  [libstdc++-arm-none-eabi-newlib]="the C++ headers (cstdint, new) for the Cortex-M3 cross build"
  [clang-format]="checks the firmware's C++ formatting in make test"
  [chromium]="the real browser that the interface tests drive through Playwright"
  [iproute2]="network namespaces for the remote-operation tests"
  [openssl]="makes the throwaway CA and certificates of the remote-operation (Zenoh TLS) tests"
)
missing=()
for pkg in "${!WHY[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  for pkg in "${missing[@]}"; do echo "setup: installing $pkg: ${WHY[$pkg]}"; done
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
stamp=.venv/.palmpick-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  [ -x .venv/bin/uv ] || .venv/bin/python -m pip install -q uv
  echo "setup: installing palmpick and its extras into .venv"
  # --compile-bytecode: where PYTHONDONTWRITEBYTECODE is set (this CI's machines) nothing would ever be
  # cached, and every `palmpick` process would compile numba, numpy, mujoco... from source (2.6 s, not 1 s)
  .venv/bin/uv pip install -q --compile-bytecode --python .venv/bin/python -e ".[all]"
  touch "$stamp"
fi
