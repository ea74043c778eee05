#!/usr/bin/env bash
# Installs what egoexo needs on Debian 12 (bookworm), idempotently: Debian packages only when one
# is missing, npm packages for the browser tests only when package-lock.json changed.
#   scripts/install-deps.sh          build and run dependencies
#   scripts/install-deps.sh --test   also the test tools (Chromium, Node packages)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake ninja-build pkg-config
  libembree-dev libeigen3-dev libopencv-dev libceres-dev libwebsockets-dev libturbojpeg0-dev
  nlohmann-json3-dev libassimp-dev libtbb-dev
  # The EGL render backend: headless EGL, OpenGL ES 3, and Mesa's drivers (llvmpipe without a GPU).
  libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  libgtest-dev libgmock-dev libbenchmark-dev
  # Live video over the network (--gst, --bluerov2: H.264 over RTP/UDP through OpenCV's GStreamer).
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-libav)
with_tests=0
[[ "${1:-}" == "--test" ]] && with_tests=1
if (( with_tests )); then
  packages+=(chromium)
  # The live-stream test sends H.264 over RTP with gst-launch-1.0 (x264enc is in -ugly).
  packages+=(gstreamer1.0-tools gstreamer1.0-plugins-ugly)
  # The TLS test makes its own certificate; the terminal's QR code is read back with zbarimg.
  packages+=(openssl zbar-tools)
  command -v node >/dev/null || packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if (( ${#missing[@]} )); then
  echo "installing Debian packages: ${missing[*]}"
  SUDO=""
  [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if (( with_tests )); then
  # node_modules is rebuilt only when the lock file is newer than the last install.
  if [[ ! -f tests/node_modules/.package-lock.json || tests/package-lock.json -nt tests/node_modules/.package-lock.json ]]; then
    echo "installing npm packages for the tests"
    (cd tests && npm ci --no-audit --no-fund --loglevel=error)
  fi
fi
