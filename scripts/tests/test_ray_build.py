"""The Ray recipe of docs/database-build.md: a local Ray cluster on this machine builds the
shards as tasks calling the graspmatch binary, and the merge is the unsharded build, byte
for byte, physics labels included. Run by scripts/ray-tests.sh."""

import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "ray_build.py")
BIN = os.environ.get("GRASPMATCH_BIN", "graspmatch")
# A small dataset with physics labels: what is spread includes the trials.
BUILD = ["--good", "12", "--bad", "9", "--colliding", "3", "--max-candidates", "600",
         "--labels", "both", "--trials", "2"]


def run(*args):
    return subprocess.run(list(args), capture_output=True, text=True)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("ray")
    objects = d / "objects"
    o = run(BIN, "objects", "generate", "--count", "2", "--seed", "3", "--out", str(objects))
    assert o.returncode == 0, o.stderr
    whole = d / "whole.gmdb"
    o = run(BIN, "build-db", "--objects", str(objects), "--out", str(whole), *BUILD)
    assert o.returncode == 0, o.stderr
    return d, objects, whole.read_bytes()


def ray_build(objects, out, *extra):
    return run(sys.executable, SCRIPT, "--objects", str(objects), "--shards", "2",
               "--num-cpus", "2", "--bin", BIN, "--out", str(out), *extra, "--", *BUILD)


def test_shards_on_a_local_cluster_merge_into_the_whole_build(built):
    d, objects, whole = built
    out = d / "ray.gmdb"
    o = ray_build(objects, out, "--work-dir", str(d / "shards"))
    assert o.returncode == 0, o.stderr
    assert out.read_bytes() == whole
    # The shards stay where they were asked to go, one object each.
    for k in (1, 2):
        info = run(BIN, "db", "info", str(d / "shards" / f"part-{k}.gmdb"))
        assert info.returncode == 0 and info.stdout.count(".stl") == 1, info.stdout


def test_shards_shipped_through_the_object_store_merge_into_the_whole_build(built):
    d, objects, whole = built
    out = d / "shipped.gmdb"
    o = ray_build(objects, out, "--ship")
    assert o.returncode == 0, o.stderr
    assert out.read_bytes() == whole
    assert not any(p.name.startswith(".shards-") for p in d.iterdir())


def test_a_failing_shard_fails_the_build_and_writes_nothing(built):
    d, objects, _ = built
    out = d / "failed.gmdb"
    o = run(sys.executable, SCRIPT, "--objects", str(objects), "--shards", "2",
            "--num-cpus", "2", "--bin", BIN, "--out", str(out), "--", "--good", "-3")
    assert o.returncode != 0
    assert "shard" in o.stderr and "--good" in o.stderr, o.stderr
    assert not out.exists()
