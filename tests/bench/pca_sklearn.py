#!/usr/bin/env python3
"""scikit-learn's side of the PCA comparison, and the table (deploy/bench-pca.sh).

  pca_sklearn.py run DIR REPS              times scikit-learn on the files that
                                           nrmc-bench-pca-sklearn wrote, one line per case
  pca_sklearn.py table LINES_FILE          the table from both sides' lines (medians)

The cases and the accuracy measure are those of tests/bench/pca_sklearn_bench.cc
(see its header): IncrementalPCA(n_components=min(D, 10)).partial_fit over
M = 10 000 samples in batches of 10 and 100; PCA(n_components=min(D, 10)) with
svd_solver='full', and with svd_solver='auto' (what scikit-learn picks: the
solver it chose is printed in the table).
"""
import statistics
import sys
import time

KEEP = 10
CARRY = 5
DIMS = (8, 200, 2000)


def accuracy(np, exact, components, eigenvalues):
    """Largest principal angle of the top-5 subspace, largest relative top-5 eigenvalue error."""
    e = exact[1:1 + CARRY].T          # D x 5
    u = components[:CARRY].T          # D x 5
    sine = np.linalg.norm(u - e @ (e.T @ u), 2)
    angle = float(np.arcsin(min(max(sine, 0.0), 1.0)))
    lam = exact[0, :CARRY]
    rel = float(np.max(np.abs(eigenvalues[:CARRY] - lam) / lam))
    return angle, rel


def run(directory, reps):
    import numpy as np
    import sklearn
    from sklearn.decomposition import PCA, IncrementalPCA
    print(f"# sklearn {sklearn.__version__} numpy {np.__version__}", file=sys.stderr)
    for d in DIMS:
        x = np.load(f"{directory}/x_{d}.npy")
        exact = np.load(f"{directory}/exact_{d}.npy")
        m = x.shape[0]
        keep = min(d, KEEP)
        for _ in range(reps):
            for batch in (10, 100):
                ipca = IncrementalPCA(n_components=keep, batch_size=batch)
                t0 = time.perf_counter()
                for j in range(0, m, batch):
                    ipca.partial_fit(x[j:j + batch])
                t1 = time.perf_counter()
                a = accuracy(np, exact, ipca.components_, ipca.explained_variance_)
                print(f"sklearn\t{d}\tincremental\t{batch}\t{(t1 - t0) / m:.9g}\t{a[0]:.3e}\t{a[1]:.3e}", flush=True)
            for solver, name in (("full", "fit-full"), ("auto", "fit-truncated")):
                pca = PCA(n_components=keep, svd_solver=solver)
                t0 = time.perf_counter()
                pca.fit(x)
                t1 = time.perf_counter()
                a = accuracy(np, exact, pca.components_, pca.explained_variance_)
                print(f"sklearn\t{d}\t{name}:{pca._fit_svd_solver}\t0\t{t1 - t0:.9g}\t{a[0]:.3e}\t{a[1]:.3e}",
                      flush=True)


def seconds(s):
    if s < 1e-3:
        return f"{s * 1e6:.2f} us"
    if s < 1:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def table(path):
    rows = {}   # (d, case, batch) -> side -> [times], accuracy (worst over repetitions)
    solver = {}
    for line in open(path):
        if not line.strip() or line.startswith("#"):
            continue
        side, d, case, batch, t, angle, rel = line.split("\t")
        if ":" in case:
            case, solver[(int(d), case)] = case.split(":")
        r = rows.setdefault((int(d), case, int(batch)), {}).setdefault(side, {"t": [], "angle": 0.0, "rel": 0.0})
        r["t"].append(float(t))
        r["angle"] = max(r["angle"], float(angle))
        r["rel"] = max(r["rel"], float(rel))
    order = {"incremental": 0, "fit-full": 1, "fit-truncated": 2}
    print("| D | case | batch | sklearn time | nrmc time | ratio sklearn/nrmc | sklearn angle (rad) | nrmc angle (rad) "
          "| sklearn eig rel err | nrmc eig rel err | reps |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    worst = None
    for (d, case, batch) in sorted(rows, key=lambda k: (k[0], order[k[1]], k[2])):
        sides = rows[(d, case, batch)]
        if "sklearn" not in sides or "nrmc" not in sides:
            continue
        sk, nr = sides["sklearn"], sides["nrmc"]
        ts, tn = statistics.median(sk["t"]), statistics.median(nr["t"])
        ratio = ts / tn
        worst = ratio if worst is None else min(worst, ratio)
        unit = "/sample" if case == "incremental" else "/fit"
        label = case if case == "incremental" else f"{case} (sklearn {solver.get((d, case), '?')})"
        print(f"| {d} | {label} | {batch if batch else '-'} | {seconds(ts)}{unit} | {seconds(tn)}{unit} | "
              f"**{ratio:.2f}x** | {sk['angle']:.1e} | {nr['angle']:.1e} | {sk['rel']:.1e} | {nr['rel']:.1e} | "
              f"{len(sk['t'])}/{len(nr['t'])} |")
    print(f"\nsmallest ratio: {worst:.2f}x")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "run":
        run(sys.argv[2], int(sys.argv[3]))
    elif len(sys.argv) == 3 and sys.argv[1] == "table":
        table(sys.argv[2])
    else:
        sys.exit(__doc__)
