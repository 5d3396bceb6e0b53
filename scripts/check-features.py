#!/usr/bin/env python3
"""Checks that every build CI makes resolves each shared dependency with the same features.

`cargo test --workspace`, the Python package's `maturin build` (the package alone) and the ROS 2
node (a workspace of its own) each resolve features for what they select. Where they differ,
a crate and everything above it are compiled again (rapier3d alone takes minutes). The
`graspmatch-workspace-hack` crate lists the union, and the Python package and the ROS 2 node
depend on it; this script prints any crate whose features still differ, and exits 1.
Run from the repository root (needs cargo):  scripts/check-features.py
"""
import subprocess
import sys


def tree(args):
    out = subprocess.run(
        ["cargo", "tree", "--prefix", "none", "-f", "{p}|{f}", *args],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    seen = {}
    for line in out.splitlines():
        if "|" not in line:
            continue
        pkg, feats = line.split("|", 1)
        pkg = pkg.replace("(*)", "").strip()
        if "(/" in pkg:  # a path crate of this repository: built from its own sources
            continue
        seen.setdefault(pkg, set()).add(
            ",".join(sorted(f for f in feats.replace("(*)", "").strip().split(",") if f))
        )
    return seen


ROS = ["--manifest-path", "crates/graspmatch-ros2/Cargo.toml"]
builds = {
    "cargo test --workspace": tree(["--workspace", "-e", "normal,build,dev"]),
    "maturin build (graspmatch-python)": tree(["-p", "graspmatch-python", "-e", "normal,build"]),
    "ros2 cargo test": tree([*ROS, "-e", "normal,build,dev"]),
    "ros2 cargo build": tree([*ROS, "-e", "normal,build"]),
}
names = list(builds)
bad = 0
for pkg in sorted(set().union(*builds.values())):
    found = {n: builds[n][pkg] for n in names if pkg in builds[n]}
    if len(found) > 1 and len({frozenset(v) for v in found.values()}) > 1:
        bad += 1
        print(pkg)
        for n, v in found.items():
            print(f"    {n}: {' | '.join(sorted(v))}")
if bad:
    print(f"{bad} shared crates are built with different features: add the union to "
          "crates/graspmatch-workspace-hack/Cargo.toml", file=sys.stderr)
    sys.exit(1)
print("every shared crate has the same features in every build")
