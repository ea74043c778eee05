#!/usr/bin/env bash
# The two commands of the README:
#   ./run.sh demo [server flags]   install, build, start the demo server (http://127.0.0.1:8080/)
#   ./run.sh test                  install, build, run every test
# Both are idempotent: a second run installs nothing and rebuilds incrementally.
set -euo pipefail
cd "$(dirname "$0")"
cmd="${1:-demo}"
shift || true

build() {
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DEGOEXO_BUILD_TESTS="$1" >/dev/null
  cmake --build build -j "${EGOEXO_JOBS:-2}"
}

case "$cmd" in
  demo)
    scripts/install-deps.sh
    build OFF
    exec build/bin/egoexo-server --demo "$@"
    ;;
  test)
    scripts/install-deps.sh --test
    build ON
    cd build && ctest --output-on-failure -j "${EGOEXO_JOBS:-2}" "$@"
    ;;
  *)
    echo "usage: ./run.sh demo [egoexo-server flags] | ./run.sh test [ctest flags]" >&2
    exit 2
    ;;
esac
