#!/usr/bin/python3
"""ROC AUC of segment descriptors by the completeness of the positive pairs.

segmap-eval's ROC takes every observation pair of two corresponding tracks as a positive, so most of
its positives hold a partial observation (at most a quarter of the segment for half of them on the
demo's test drive). This splits the AUC by the smaller completeness of the pair, against the same kind
of negatives (random observation pairs with centroids more than 20 m apart), to show where a
descriptor loses.

  segmap-eval --data test.h5 --model segmap=model.pt --baseline eigen --set write_descriptors=true --out EV
  experiments/roc_by_completeness.py test.h5 EV/descriptors-segmap.npy EV/descriptors-eigen.npy

Prints one line per descriptor; the "all" column reproduces segmap-eval's AUC to about 0.001 (it samples
200 000 negatives with its own seed).
"""
import collections
import sys

import h5py
import numpy as np


def main():
    if len(sys.argv) < 3:
        sys.stderr.write(__doc__)
        sys.exit(2)
    f = h5py.File(sys.argv[1], "r")
    o = f["observations"]
    seq, track, scan = o["sequence"][:], o["track"][:], o["scan"][:]
    npts = np.diff(o["point_offset"][:])
    cen = o["centroid"][:]
    ca, cb = f["correspondences/a"][:], f["correspondences/b"][:]
    n = len(track)
    key = list(zip(seq.tolist(), track.tolist()))
    last = {}
    for i in range(n):
        if key[i] not in last or scan[i] > scan[last[key[i]]]:
            last[key[i]] = i
    comp = np.array([npts[i] / max(1, npts[last[key[i]]]) for i in range(n)])
    obs_of = collections.defaultdict(list)
    for i in range(n):
        obs_of[key[i]].append(i)
    pos, done = [], set()
    for a, b in zip(ca, cb):
        ta, tb = key[a], key[b]
        if ta == tb or (min(ta, tb), max(ta, tb)) in done:
            continue
        done.add((min(ta, tb), max(ta, tb)))
        pos += [(i, j) for i in obs_of[ta] for j in obs_of[tb]]
    pos = np.array(pos)
    rng = np.random.default_rng(0)
    neg = []
    while len(neg) < 200000:
        i, j = rng.integers(0, n, 2)
        if seq[i] == seq[j] and np.linalg.norm(cen[i] - cen[j]) > 20:
            neg.append((i, j))
    neg = np.array(neg)
    mc = np.minimum(comp[pos[:, 0]], comp[pos[:, 1]])
    los = [0.25, 0.5, 0.9]
    print("positive pairs: %d from %d track pairs; with min completeness >= %s: %s" % (
        len(pos), len(done), "/".join(map(str, los)), "/".join(str(int((mc >= lo).sum())) for lo in los)))
    print("descriptor | AUC all | " + " | ".join("min completeness >= %.2f" % lo for lo in los))
    for path in sys.argv[2:]:
        d = np.load(path)
        if d.shape[0] != n:
            sys.exit("%s: %d rows for %d observations" % (path, d.shape[0], n))
        if not np.isfinite(d).all():
            sys.exit("%s: non-finite descriptors" % path)
        dp = np.linalg.norm(d[pos[:, 0]] - d[pos[:, 1]], axis=1)
        dn = np.sort(np.linalg.norm(d[neg[:, 0]] - d[neg[:, 1]], axis=1))

        def auc(x):  # P(positive distance < negative distance)
            return 1.0 - np.mean(np.searchsorted(dn, x) / len(dn))

        print("%s | %.3f | %s" % (path, auc(dp), " | ".join("%.3f" % auc(dp[mc >= lo]) for lo in los)))


if __name__ == "__main__":
    main()
