#!/usr/bin/python3
"""How ordered the particles' clusters are: the local bond-orientational order of 2D snapshots.

    /usr/bin/python3 scripts/cluster_order.py PARTICLES_H5 [PARTICLES_H5 ...] [--grid G]
                                              [--cutoff RC] [--markdown FILE]
    /usr/bin/python3 scripts/cluster_order.py --self-test

Each PARTICLES_H5 is a particle run's particles.h5 with snapshots (observables.snapshot_tau), in a
square periodic box.
For every disk j, psi6_j = (1/n_j) sum_k exp(6 i theta_jk) over its n_j neighbours closer than
RC (default 1.4 sigma, inside the first minimum of g(r) of the dense disk liquid and solid);
|psi6_j| is 1 in a perfect triangular lattice and about 1/sqrt(n_j) for neighbours at random
angles. The disks are binned by the area fraction of their cell on a G x G grid (default 64, the
coupled cases' grid), and each bin gives its mass fraction, the mean |psi6| and the mean number
of neighbours. Several files (an ensemble of seeds) give the mean and standard error over them.

Elastic equilibrium states at the same phi are the yardstick (docs/clustered_state.md): a
cluster whose |psi6| stays below the equilibrium value at its density is a disordered
(polycrystalline or glassy) packing, not a crystal. Needs numpy and h5py only.
"""
import argparse
import json
import math
import os
import sys

import h5py
import numpy as np

BANDS = ((0.0, 0.5), (0.5, 0.7), (0.7, 0.8), (0.8, 1.0))


def neighbour_pairs(r, L, rc):
    """(i, j, dx) for every ordered pair closer than rc in the periodic square box L."""
    m = max(3, int(L // rc))
    w = L / m
    c = np.floor(r / w).astype(np.int64) % m
    cid = c[:, 0] * m + c[:, 1]
    order = np.argsort(cid, kind="stable")
    sorted_cid = cid[order]
    cells = np.arange(m * m)
    start = np.searchsorted(sorted_cid, cells, "left")
    count = np.searchsorted(sorted_cid, cells, "right") - start
    I, J = [], []
    for ox in (-1, 0, 1):
        for oy in (-1, 0, 1):
            nc = ((c[:, 0] + ox) % m) * m + (c[:, 1] + oy) % m
            cnt = count[nc]
            for k in range(int(cnt.max(initial=0))):
                i = np.nonzero(cnt > k)[0]
                I.append(i)
                J.append(order[start[nc[i]] + k])
    I = np.concatenate(I)
    J = np.concatenate(J)
    d = r[J] - r[I]
    d -= L * np.round(d / L)
    keep = (I != J) & (np.hypot(d[:, 0], d[:, 1]) < rc)
    return I[keep], J[keep], d[keep]


def psi6(r, L, rc):
    """|psi6| and the neighbour count of every disk."""
    N = len(r)
    I, _, d = neighbour_pairs(r, L, rc)
    theta = np.arctan2(d[:, 1], d[:, 0])
    re = np.bincount(I, np.cos(6 * theta), N)
    im = np.bincount(I, np.sin(6 * theta), N)
    nb = np.bincount(I, minlength=N)
    return np.where(nb > 0, np.hypot(re, im) / np.maximum(nb, 1), 0.0), nb


def cell_phi(r, L, grid):
    """Area fraction of each disk's cell on the grid (sigma = 1)."""
    c = np.floor(r / (L / grid)).astype(np.int64) % grid
    counts = np.zeros((grid, grid))
    np.add.at(counts, (c[:, 0], c[:, 1]), 1.0)
    phi_cells = counts * (math.pi / 4) / (L / grid) ** 2
    return phi_cells[c[:, 0], c[:, 1]]


def bands(r, L, grid, rc):
    """Per phi band: (mass fraction, mean |psi6|, mean neighbours), nan where a band is empty."""
    order, nb = psi6(r, L, rc)
    phi = cell_phi(r, L, grid)
    rows = []
    for lo, hi in BANDS:
        sel = (phi >= lo) & (phi < hi)
        if sel.any():
            rows.append((sel.mean(), order[sel].mean(), nb[sel].mean()))
        else:
            rows.append((0.0, math.nan, math.nan))
    return rows


def read_snapshots(path):
    """[(tau, positions, L)] of a particle run's snapshots (2D)."""
    with h5py.File(path, "r") as f:
        if "particles/all/position" not in f:
            raise SystemExit(f"{path}: no particles/all/position (run with observables.snapshot_tau)")
        if "parameters/summary" in f:
            boundary = json.loads(f["parameters/summary"][()]).get("boundary", "periodic")
            if boundary != "periodic":
                raise SystemExit(f"{path}: boundary {boundary!r}: periodic boxes only "
                                 "(the neighbours are found across the box's edges)")
        pos = f["particles/all/position/value"]
        times = f["particles/all/position/step"][:]
        edges = f["particles/all/box/edges/value"][:]
        if pos.shape[2] != 2:
            raise SystemExit(f"{path}: dimension {pos.shape[2]}: psi6 is the 2D order parameter")
        N = pos.shape[1]
        taus = 2.0 * times / N  # the step of a snapshot is its collision count
        out = []
        for s in range(pos.shape[0]):
            L = float(edges[s][0][0])
            if abs(float(edges[s][1][1]) - L) > 1e-9 * L:
                raise SystemExit(f"{path}: box {edges[s][0][0]} x {edges[s][1][1]}: "
                                 "square periodic boxes only")
            out.append((float(taus[s]), np.mod(pos[s], L), L))
        return out


def self_test():
    """Analytic limits: a triangular lattice has |psi6| = 1 with 6 neighbours, rotated or not;
    neighbours at random angles give <|psi6|^2> = 1/n."""
    a, nx = 1.05, 40  # lattice spacing (sigma), cells along x
    ny = 2 * round(nx / math.sqrt(3))  # even: rows alternate
    L = nx * a
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = (i + 0.5 * (j % 2)) * a
    y = j * a * math.sqrt(3) / 2
    # a box that is periodic for the lattice needs Ly = ny a sqrt(3)/2; rescale y to L (a small
    # strain keeps the neighbours at distance ~a and the angles near 60 degrees).
    y *= L / (ny * a * math.sqrt(3) / 2)
    r = np.column_stack([x.ravel(), y.ravel()])
    order, nb = psi6(r, L, 1.4)
    strain = L / (ny * a * math.sqrt(3) / 2) - 1
    assert np.all(nb == 6), f"lattice neighbours {np.unique(nb)}"
    assert order.min() > 1 - 4 * abs(strain) - 1e-12, f"lattice |psi6| {order.min()}"
    # random angles: n = 6 unit bonds per site, <|psi6|^2> = 1/6 (exactly, in expectation)
    rng = np.random.default_rng(1)
    th = rng.uniform(0, 2 * np.pi, (20000, 6))
    m2 = np.mean(np.abs(np.exp(6j * th).mean(axis=1)) ** 2)
    assert abs(m2 - 1 / 6) < 5 * (1 / 6) / math.sqrt(20000), f"random bonds <|psi6|^2> = {m2}"
    print(f"self-test passed: lattice |psi6| >= {order.min():.6f} (strain {strain:.2e}), "
          f"random bonds <|psi6|^2> = {m2:.4f} (1/6 = {1/6:.4f})")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*")
    ap.add_argument("--grid", type=int, default=64)
    ap.add_argument("--cutoff", type=float, default=1.4)
    ap.add_argument("--markdown")
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    if a.self_test:
        self_test()
        return
    if not a.files:
        ap.error("give at least one particles.h5 (or --self-test)")
    if a.grid < 2 or not (1.0 < a.cutoff < 3.0):
        ap.error(f"--grid {a.grid} must be >= 2 and --cutoff {a.cutoff} in (1, 3) sigma")
    per_tau = {}
    for path in a.files:
        for tau, r, L in read_snapshots(path):
            per_tau.setdefault(round(tau, 6), []).append(bands(r, L, a.grid, a.cutoff))
    head = "| tau | " + " | ".join(f"phi {lo}-{hi}: mass, <abs psi6>, neighbours" for lo, hi in BANDS)
    lines = [f"{', '.join(a.files)} ({len(a.files)} runs, cells of L/{a.grid}, cutoff {a.cutoff} sigma):",
             "", head + " |", "|---" * (len(BANDS) + 1) + "|"]
    for tau in sorted(per_tau):
        runs = np.array(per_tau[tau])  # runs x bands x 3
        cells = []
        for b in range(len(BANDS)):
            v = runs[:, b, :]
            ok = np.isfinite(v[:, 1])
            if not ok.any():
                cells.append("–")
                continue
            mean = v[ok].mean(axis=0)
            err = v[ok].std(axis=0, ddof=1) / math.sqrt(ok.sum()) if ok.sum() > 1 else None
            psi = f"{mean[1]:.3f}" + (f" ± {err[1]:.3f}" if err is not None else "")
            cells.append(f"{mean[0]:.3f}, {psi}, {mean[2]:.2f}")
        lines.append(f"| {tau:g} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if a.markdown:
        with open(a.markdown + ".tmp", "w") as f:
            f.write(text)
        os.replace(a.markdown + ".tmp", a.markdown)


if __name__ == "__main__":
    main()
