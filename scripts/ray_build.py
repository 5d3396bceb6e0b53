#!/usr/bin/env python3
"""A database build spread over a Ray cluster: one task per shard, then the merge.

Each task runs `graspmatch build-db --shard K/N` (the K-th of N deterministic pieces, by
object: its sampling, quality metric and, with `--labels physics|both`, its physics trials)
on whichever node Ray gives it; the driver then runs `graspmatch db merge` of the shards in
order, which writes the same bytes as the unsharded build (docs/database-build.md).

    python scripts/ray_build.py --objects MESHES --shards 64 --out db.gmdb \\
        [--address auto] [--cpus-per-task 8] [--work-dir DIR] [--ship] \\
        [-- EXTRA BUILD-DB ARGS...]

Without --address a local cluster is started on this machine (what the test does). With
--address auto (or ray://HOST:10001) the tasks run on an existing cluster; the mesh folder,
the `graspmatch` binary (--bin, default the one on PATH) and --work-dir must then be at the
same path on every node (a shared file system), unless --ship is given: each task then sends
its shard's bytes back through Ray's object store and the driver writes them (shards of a
few hundred MB are fine; for larger ones use a shared file system). A task that fails is
retried by Ray (max_retries); the same inputs give the same shard file.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile

import ray


@ray.remote(num_cpus=1, max_retries=2)
def build_shard(binary, objects, k, n, out, extra, ship, threads):
    """Builds shard k of n into `out` (a file on the node) on `threads` threads; returns
    its path, or its bytes with `ship`."""
    os.makedirs(os.path.dirname(out), exist_ok=True)
    cmd = [binary, "build-db", "--objects", *objects, "--shard", f"{k}/{n}", "--out", out, *extra]
    # The build's thread pool as large as the CPUs Ray reserved for the task, no larger.
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"shard {k}/{n}: {' '.join(cmd)}: {done.stderr.strip()}")
    if not ship:
        return out
    with open(out, "rb") as f:
        data = f.read()
    os.remove(out)
    return data


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", required=True, help="mesh files or folders")
    ap.add_argument("--shards", type=int, required=True, help="number of shards (tasks)")
    ap.add_argument("--out", required=True, help="the merged database to write")
    ap.add_argument("--address", default=None, help="a Ray cluster (default: start a local one)")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local cluster")
    ap.add_argument("--cpus-per-task", type=int, default=1,
                    help="CPUs each shard's build reserves and uses (its thread count)")
    ap.add_argument("--bin", default=shutil.which("graspmatch") or "graspmatch",
                    help="the graspmatch binary, same path on every node")
    ap.add_argument("--work-dir", default=None,
                    help="where shards are written (default: a folder beside --out)")
    ap.add_argument("--ship", action="store_true",
                    help="send shards back through the object store (no shared file system)")
    ap.add_argument("extra", nargs="*", help="more build-db arguments, after --")
    a = ap.parse_args(argv)
    if a.shards < 1:
        ap.error("--shards must be at least 1")
    if a.cpus_per_task < 1:
        ap.error("--cpus-per-task must be at least 1")
    binary = os.path.abspath(a.bin) if os.path.exists(a.bin) else a.bin
    objects = [os.path.abspath(o) for o in a.objects]
    out = os.path.abspath(a.out)
    work = os.path.abspath(a.work_dir) if a.work_dir else tempfile.mkdtemp(
        prefix=".shards-", dir=os.path.dirname(out) or ".")
    ray.init(address=a.address, num_cpus=a.num_cpus if a.address is None else None,
             include_dashboard=False, log_to_driver=False)
    try:
        parts = [os.path.join(work, f"part-{k}.gmdb") for k in range(1, a.shards + 1)]
        task = build_shard.options(num_cpus=a.cpus_per_task)
        refs = [task.remote(binary, objects, k, a.shards, parts[k - 1], a.extra, a.ship,
                            a.cpus_per_task)
                for k in range(1, a.shards + 1)]
        results = ray.get(refs)
        if a.ship:
            os.makedirs(work, exist_ok=True)
            for path, data in zip(parts, results):
                with open(path, "wb") as f:
                    f.write(data)
        merged = subprocess.run([binary, "db", "merge", *parts, "--out", out],
                                capture_output=True, text=True)
        if merged.returncode != 0:
            sys.exit(f"ray_build: db merge: {merged.stderr.strip()}")
        print(f"ray_build: {a.shards} shards merged into {out}")
    finally:
        ray.shutdown()
        if not a.work_dir:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
