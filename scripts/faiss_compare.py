"""The exhaustive scan of `graspmatch bench match` against FAISS's IndexBinaryFlat on the
same bits (issue 16, point 3).

Reads a graspmatch database (format version 2: every grid as its occupied bits), lays each
entry's levels end to end as one binary code (10,104 bytes for the default 40/25/10/5
levels), and times FAISS's exhaustive Hamming k-NN over them with the same queries count,
k and threads as graspmatch's exhaustive scan; then runs `graspmatch bench match --json` on
the same file and prints both scan rates in bytes of database per second and their ratio.

FAISS computes a plain Hamming distance (one XOR and population count per 64 bits);
graspmatch's distance is three-state (unknown matches anything) with the gripper's cells
weighted apart, so it does more per byte: the comparison is of scan speed, not of results.

    python scripts/faiss_compare.py DB.gmdb --graspmatch target/release/graspmatch
"""

import argparse
import json
import struct
import subprocess
import sys
import time

import faiss
import numpy as np

PERFECT0 = 1 << 16


def read_codes(path):
    """The database's grids as an (N, bytes) uint8 array, levels finest first."""
    b = open(path, "rb").read()
    if b[:8] != b"GMATCHDB":
        sys.exit(f"{path}: not a graspmatch database")
    version, sections = struct.unpack_from("<II", b, 8)
    if version < 2:
        sys.exit(f"{path}: format version {version}; rewrite it with `graspmatch db merge` "
                 "(version 2 stores the occupied bits FAISS is given)")
    table = {}
    for i in range(sections):
        kind, _crc, off, length = struct.unpack_from("<IIQQ", b, 64 + 32 * i)
        table[kind] = (off, length)
    meta_off, meta_len = table[1]
    meta = json.loads(b[meta_off:meta_off + meta_len])
    n = meta["entries"]
    levels = []
    for j, cells in enumerate(meta["spec"]["levels"]):
        off, length = table[PERFECT0 + j]
        words = -(-cells ** 3 // 64)
        assert length == n * words * 8, "level size disagrees with the metadata"
        levels.append(np.frombuffer(b, dtype=np.uint64, count=n * words, offset=off)
                      .reshape(n, words))
    return np.ascontiguousarray(np.hstack(levels)).view(np.uint8)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("db")
    ap.add_argument("--graspmatch", default="target/release/graspmatch")
    ap.add_argument("--queries", type=int, default=60)
    ap.add_argument("--k", type=int, default=100)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", help="write the figures to this file too")
    a = ap.parse_args()

    codes = read_codes(a.db)
    n, nbytes = codes.shape
    index = faiss.IndexBinaryFlat(nbytes * 8)
    index.add(codes)
    faiss.omp_set_num_threads(a.threads)
    # Queries spread over the database, as graspmatch's benchmark takes them.
    q = codes[(np.arange(a.queries) * 7919) % n]
    best_batch, best_single = 0.0, 0.0
    for _ in range(3):
        t = time.perf_counter()
        index.search(q, a.k)
        best_batch = max(best_batch, a.queries * n * nbytes / (time.perf_counter() - t))
        t = time.perf_counter()
        for i in range(a.queries):
            index.search(q[i:i + 1], a.k)
        best_single = max(best_single, a.queries * n * nbytes / (time.perf_counter() - t))

    out = subprocess.run(
        [a.graspmatch, "bench", "match", "--db", a.db, "--preset", "zhang2011", "--json",
         "--queries", "200", "--exhaustive-queries", str(a.queries),
         "--reference-queries", "1", "--threads", str(a.threads)],
        check=True, capture_output=True, text=True).stdout
    gm = json.loads(out.strip().splitlines()[-1])
    ours = gm["exhaustive_bytes_per_s"]
    figures = {
        "db": a.db, "entries": n, "bytes_per_code": nbytes, "threads": a.threads,
        "queries": a.queries, "k": a.k, "faiss_version": faiss.__version__,
        "graspmatch_exhaustive_bytes_per_s": ours,
        "faiss_batch_bytes_per_s": best_batch,
        "faiss_one_query_at_a_time_bytes_per_s": best_single,
        "memory_read_bytes_per_s": gm["memory_read_bytes_per_s"],
        "graspmatch_vs_faiss_batch": ours / best_batch,
        "graspmatch_vs_faiss_one_at_a_time": ours / best_single,
    }
    print(f"{n} codes of {nbytes} bytes, {a.queries} queries, k = {a.k}, {a.threads} threads")
    print(f"  graspmatch exhaustive scan      {ours / 1e9:6.2f} GB/s")
    print(f"  FAISS IndexBinaryFlat, batch    {best_batch / 1e9:6.2f} GB/s")
    print(f"  FAISS, one query at a time      {best_single / 1e9:6.2f} GB/s")
    print(f"  memory read                     {gm['memory_read_bytes_per_s'] / 1e9:6.2f} GB/s")
    print(f"  graspmatch / FAISS: {ours / best_batch:.2f} (batch), "
          f"{ours / best_single:.2f} (one at a time)")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(figures, f, indent=2)


if __name__ == "__main__":
    main()
