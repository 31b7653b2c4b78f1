#!/usr/bin/env bash
# Installs the Debian packages nrmc needs to build and test. Idempotent: only
# missing packages are installed, and nothing is fetched when all are present.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev
  libopenblas-dev                   # PCA: BLAS dsyrk and LAPACK dsyevr (core/leading_svd.cc)
  python3-sklearn                   # deploy/bench-pca.sh: the scikit-learn side of the PCA table
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  libopencv-calib3d-dev   # tests compare our projection with cv::projectPoints
  libopencv-videoio-dev   # nrmc-record video: cv::VideoWriter (its FFmpeg back-end writes H.264 with libx264)
  ffmpeg                  # ffprobe: tests/recorder judges the video of a run with it
  libopencv-video-dev     # natural features: pyramidal Lucas-Kanade (core/lk_tracker.cc)
  libgtest-dev libgmock-dev libbenchmark-dev
  cyclonedds-dev cyclonedds-tools   # DDS transport (C API, idlc) and ddsperf
  libprotobuf-dev protobuf-compiler # configuration, compose files, persisted data
  iproute2 procps                   # ip netns for multi-host tests; pgrep/ps in tests
  clang libclang-rt-14-dev          # the libFuzzer harnesses (deploy/fuzz.sh): clang, libFuzzer, sanitizers
  openssl libssl-dev                # DDS Security: deploy/security-pki.sh, the credential check
  tshark                            # tests/security: no plaintext on the wire (deploy/tshark-capture.sh)
  iceoryx                           # shared memory: iox-roudi, the daemon Cyclone's iceoryx path needs
  zlib1g-dev libzstd-dev            # MCAP recordings: CRC-32 (zlib's crc32), zstd chunks (components/mcap)
  dpkg-dev file                     # cpack -G DEB: dpkg-shlibdeps finds the package's dependencies (tests/package)
  libwebsocketpp-dev libasio-dev    # nrmc-bridge: the Foxglove WebSocket server (websocketpp over standalone asio)
  nlohmann-json3-dev                # nrmc-bridge: its clients' JSON messages (components/bridge)
)
# The recordings' third-party judge (deploy/npm-judge.sh, tests/recorder) runs on node and npm:
# Debian's when there are none (a node from elsewhere that brings its own npm is kept).
if ! command -v npm >/dev/null; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install: all ${#packages[@]} packages present"
  exit 0
fi

sudo=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null; then sudo=(sudo); else
    echo "install: need root (or sudo) to install: ${missing[*]}" >&2
    exit 1
  fi
fi
echo "install: installing ${missing[*]}"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
