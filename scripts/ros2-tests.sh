#!/usr/bin/env bash
# Builds the ROS 2 node (crates/graspmatch-ros2, a workspace of its own, in the main target
# folder), runs its Rust tests, then its tests against Eclipse Cyclone DDS's Python binding
# inside a network namespace of their own: DDS discovery multicasts, and must not reach the
# machine's interfaces. The namespace has loopback and a veth pair whose both ends stay in
# it (RustDDS refuses loopback locators, so it needs an interface that is not loopback).
# Needs python3 with venv, unshare and ip; run by .ci/run.
#   scripts/ros2-tests.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
MANIFEST=crates/graspmatch-ros2/Cargo.toml
cargo fmt --manifest-path "$MANIFEST" --check
cargo clippy -q --manifest-path "$MANIFEST" --target-dir target --all-targets -- -D warnings
cargo test -q --manifest-path "$MANIFEST" --target-dir target
# The CLI the DDS test compares against, built as `cargo test --workspace` builds it.
cargo test -q --workspace --no-run
cargo build -q --manifest-path "$MANIFEST" --target-dir target
if ! command -v ip >/dev/null || ! command -v unshare >/dev/null; then
  apt-get update -qq && apt-get install -y -qq iproute2 util-linux >/dev/null
fi
VENV=${GRASPMATCH_ROS2_VENV:-target/ros2-venv}
if [[ ! -x "$VENV/bin/python" ]]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "cyclonedds>=0.10.5" "numpy>=1.21" "pytest>=7" "pypng>=0.20220715"
export GRASPMATCH_BIN="$PWD/target/debug/graspmatch" GRASPMATCH_ROS2_BIN="$PWD/target/debug/graspmatch-ros2"
unshare --net -- bash -c '
  set -euo pipefail
  ip link set lo up
  ip link add gm0 type veth peer name gm1
  ip addr add 10.201.0.1/24 dev gm0
  ip link set gm0 multicast on up
  ip link set gm1 up
  ip route add 224.0.0.0/4 dev gm0
  cd crates/graspmatch-ros2/tests
  exec "$0" -m pytest -q -p no:cacheprovider . "$@"
' "$PWD/$VENV/bin/python" "$@"
