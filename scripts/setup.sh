#!/usr/bin/env bash
# Sets up palmpick from a fresh clone, in one of two sets (the Makefile's `demo` and `test` use them):
#   scripts/setup.sh demo   what `make demo` needs: the simulator and the browser interface
#   scripts/setup.sh all    what `make test` needs: everything (the default)
# System packages are installed only when missing, each with the reason; Python packages go into a local
# .venv. Re-running is cheap: each set leaves a stamp in .venv and is skipped while pyproject.toml is older.
set -euo pipefail
cd "$(dirname "$0")/.."
export UV_PYTHON_DOWNLOADS=never
set_name=${1:-all}

# Debian packages and why palmpick needs each one. The demo's set is small: the user's own browser opens
# the interface's page, so no chromium; only the IK's small C extension is compiled.
declare -A WHY_DEMO=(
  [python3-venv]="creates palmpick's local environment (.venv)"
  [gcc]="compiles the inverse kinematics' C extension (src/palmpick/arm/_ik_c) at install"
  [python3-dev]="the Python headers that C extension is built against"
  [libegl1]="the simulator's camera renders off-screen through EGL (MUJOCO_GL=egl)"
  [libgl1-mesa-dri]="Mesa's software OpenGL for that camera on a machine without a GPU driver"
)
declare -A WHY_TEST=(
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
  [nodejs]="runs the official leapjs client against palmpick's fake Leap service (tests/test_hand_leapjs.py)"
  [npm]="installs that client (leapjs 0.6.4) from the npm registry into a cache outside the repo"
)
# a package whose command is already on the PATH from elsewhere (Node from its vendor's own package ships
# npm with it, and Debian's npm would conflict with it) is not asked for again
declare -A CMD=([nodejs]=node [npm]=npm)
# Python extras (pyproject.toml): sim = MuJoCo, ui = viser (the interface's server), record = MCAP (the
# interface records every session); all = every extra:
# the hardware backends, MCAP recording, remote operation, the camera, the benchmarks' peers, the tests.
case "$set_name" in
  demo) extras="sim,ui,record" ;;
  all) extras="all" ;;
  *) echo "setup: unknown set '$set_name' (demo or all)" >&2; exit 2 ;;
esac

declare -A WHY=()
for pkg in "${!WHY_DEMO[@]}"; do WHY[$pkg]=${WHY_DEMO[$pkg]}; done
if [ "$set_name" = all ]; then
  for pkg in "${!WHY_TEST[@]}"; do WHY[$pkg]=${WHY_TEST[$pkg]}; done
fi
missing=()
for pkg in "${!WHY[@]}"; do
  if [ -n "${CMD[$pkg]:-}" ] && command -v "${CMD[$pkg]}" >/dev/null; then continue; fi
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  if ! command -v apt-get >/dev/null; then
    for pkg in "${missing[@]}"; do echo "setup: please install $pkg: ${WHY[$pkg]}" >&2; done
    exit 1
  fi
  for pkg in "${missing[@]}"; do echo "setup: installing $pkg: ${WHY[$pkg]}"; done
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# the leapjs client the Leap wire-protocol test runs, in the cache that test reads (the same path)
if [ "$set_name" = all ]; then
  leapjs_cache=${XDG_CACHE_HOME:-$HOME/.cache}/palmpick/leapjs-0.6.4
  if [ ! -f "$leapjs_cache/node_modules/leapjs/package.json" ]; then
    echo "setup: installing leapjs@0.6.4 into $leapjs_cache: the official client the Leap protocol test runs"
    mkdir -p "$leapjs_cache"
    npm install --prefix "$leapjs_cache" --no-audit --no-fund --loglevel=error leapjs@0.6.4 >/dev/null
  fi
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
stamp_all=.venv/.palmpick-installed  # the full set (the name older checkouts used)
stamp=$stamp_all
[ "$set_name" = demo ] && stamp=.venv/.palmpick-installed-demo
# fresh: the set was installed after the last change to what the install builds (the metadata, and the IK's C
# extension, which setup.py compiles) and the extension is there
fresh() {
  [ -f "$1" ] && [ -z "$(find pyproject.toml setup.py src/palmpick/arm/_ik_c -newer "$1" -print -quit)" ] \
    && ls src/palmpick/arm/_ik.*.so >/dev/null 2>&1
}
# the full set holds the demo's: a checkout set up for `make test` needs nothing more for `make demo`
if fresh "$stamp" || fresh "$stamp_all"; then
  exit 0
fi
[ -x .venv/bin/uv ] || .venv/bin/python -m pip install -q uv
echo "setup: installing palmpick with the extras [$extras] into .venv"
# --compile-bytecode: where PYTHONDONTWRITEBYTECODE is set (this CI's machines) nothing would ever be
# cached, and every `palmpick` process would compile numba, numpy, mujoco... from source (2.6 s, not 1 s)
.venv/bin/uv pip install -q --compile-bytecode --python .venv/bin/python -e ".[$extras]"
touch "$stamp"
