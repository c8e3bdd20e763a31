#!/usr/bin/env bash
# Installs everything segmap needs from Debian 12's packages. Idempotent, and
# silent when everything is already there. Needs root (or sudo).
#
#   scripts/install-deps.sh [--viewer-tests] [--ros] [--rviz]
#     --viewer-tests: also Chromium, for the browser viewer's headless tests (tests/viewer)
#     --ros:          also Debian's ROS 1 (roscpp, rosbag, tf2, the message packages, rosmaster): bags as scan
#                     sources (--bag), segmap-convert --to bag, segmap_node and their tests (docs/ros.md)
#     --rviz:         also rviz, to watch segmap_node (implies --ros)
#   scripts/test.sh passes --viewer-tests --ros, so CI has both.
set -euo pipefail
VIEWER_TESTS=0
ROS=0
RVIZ=0
for a in "$@"; do
  case "$a" in
    --viewer-tests) VIEWER_TESTS=1 ;;
    --ros) ROS=1 ;;
    --rviz) ROS=1; RVIZ=1 ;;
    *) echo "install-deps: unknown option '$a' (known: --viewer-tests --ros --rviz)" >&2; exit 2 ;;
  esac
done

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config ccache git
  # libsegmap, trainer, dataset_tools
  libtorch-dev
  libopenblas0-openmp   # only a Recommends of libtorch: without it LibTorch trains on a much slower BLAS
                        # (docs/benchmarks.md, "Trainer")
  libgloo-dev           # headers of Gloo, which c10d's ProcessGroupGloo.hpp includes (distributed segmap-train)
  libeigen3-dev libnanoflann-dev libhdf5-dev libyaml-cpp-dev libcli11-dev catch2
  libqhull-dev          # convex hulls and their intersection (ground-truth Jaccard index)
  libembree-dev         # ray casting in the LiDAR simulator
  libceres-dev          # pose-graph optimisation
  libfaiss-dev          # FAISS 1.7.3: the approximate map index for large maps (map.index.type: faiss-ivf);
                        # optional in CMake (SEGMAP_WITH_FAISS), without it the map index is exact only
  libpcl-dev            # PCD/PLY prior maps (--map-cloud, pcl::io); test oracles, ICP refinement
  # plots and interop checks
  python3-matplotlib python3-h5py hdf5-tools
  # the segmap Python module (libsegmap/python, docs/python.md), its tests and examples
  python3-dev pybind11-dev python3-numpy python3-pytest python3-open3d
  libjs-three           # three.js r111 (MIT), inlined into the browser viewer's page at build time (docs/viewer.md)
)
# The viewer's headless-browser tests: Debian's Chromium (WebGL on the CPU through its SwiftShader).
[ "$VIEWER_TESTS" = 1 ] && PACKAGES+=(chromium)
# ROS 1 (Debian 12 packages ROS Noetic's core): the libraries and headers segmap_rosbag and segmap_node build
# against, and the tools their tests run (rosmaster, rosbag).
[ "$ROS" = 1 ] && PACKAGES+=(
  libroscpp-dev librosbag-storage-dev libtf2-ros-dev
  libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev libvisualization-msgs-dev libtf2-msgs-dev libstd-srvs-dev
  python3-rosmaster python3-rosbag python3-roslaunch python3-rostopic
)
[ "$RVIZ" = 1 ] && PACKAGES+=(rviz)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=""
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q >/dev/null
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/tmp/segmap-install-deps.log 2>&1 || {
  tail -n 30 /tmp/segmap-install-deps.log >&2
  echo "install-deps: apt-get install failed (full log: /tmp/segmap-install-deps.log)" >&2
  exit 1
}
echo "install-deps: done" >&2
