#!/usr/bin/python3
"""Particles against continuum between walls: steady channel profiles n(x), T(x).

    /usr/bin/python3 scripts/wall_profiles.py [--particles cases/walls/thermal_channel.toml]
        [--continuum cases/walls/thermal_channel_continuum.toml] [--grids 8,16,32]
        [--tau-steady 1000] [--out out/wall_profiles] [--set-particles key=value ...]
        [--check --max-n-error X --max-T-error Y]

Runs the particle channel, then the continuum at every grid (system.L = L - 1 and the
particles' mean density of centres, which fill [0.5, L - 0.5]; epsilon and wall temperatures
copied from the particle run), the finest grid also with the temperature jump switched the
other way. Compares on the particles' bins: particle profiles are time averages over the
frames from --tau-steady on and over y, T from the energy and momentum sums (the per-cell
temperature of a few particles is biased low by 1/N_cell); continuum profiles are averaged
over the same bins (density over the bin, T density-weighted). Writes report.md,
profiles.csv and profiles.png into --out; --check exits 1 unless every grid's profile is
closer to the finest than the one before it and the finest agrees with the particles within
the given relative errors.
"""
import argparse
import json
import os
import re
import subprocess
import sys

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(granflow, scene, out, sets, may_fail=False):
    """Runs a scene; a run that may fail returns its one-line error instead of a summary."""
    cmd = [granflow, "run", scene, "--out", out, "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        message = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "exit %d" % r.returncode
        if may_fail:
            return message
        sys.exit("wall_profiles: %s failed: %s" % (" ".join(cmd), message))
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def barycentric(x, f, at):
    """Interpolant through values f at the Chebyshev-Gauss-Lobatto points x."""
    n = len(x) - 1
    w = np.array([(-1.0) ** j * (0.5 if j in (0, n) else 1.0) for j in range(n + 1)])
    out = np.empty_like(at)
    for k, t in enumerate(at):
        d = t - x
        hit = np.nonzero(d == 0)[0]
        out[k] = f[hit[0]] if len(hit) else np.sum(w / d * f) / np.sum(w / d)
    return out


def continuum_bins(path, edges, shift):
    """Bin averages of the last frame's channel profiles: n over each bin, T weighted by n."""
    with h5py.File(path, "r") as f:
        x = f["grid/x"][:] + shift
        n = f["profiles/n/value"][-1]
        T = f["profiles/T/value"][-1]
        lnT = f["fields/ln_T_ref"][-1]
    T = T * np.exp(lnT)
    nb, Tb = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        lo, hi = max(a, x[0]), min(b, x[-1])
        s = np.linspace(lo, hi, 401)
        ns = barycentric(x, n, s)
        Ts = barycentric(x, T, s)
        mass = np.trapz(ns, s)
        nb.append(mass / (b - a))
        Tb.append(np.trapz(ns * Ts, s) / mass)
    fine = np.linspace(x[0], x[-1], 300)
    return np.array(nb), np.array(Tb), fine, barycentric(x, n, fine), barycentric(x, T, fine)


def particle_bins(path, tau_steady, blocks=10):
    with h5py.File(path, "r") as f:
        tau = f["fields/tau"][:]
        sel = tau >= tau_steady - 1e-9
        if sel.sum() < blocks:
            sys.exit("wall_profiles: fewer than %d particle frames after tau = %g" % (blocks, tau_steady))
        n = f["fields/n/value"][sel]  # [frame][y][x]
        e = f["fields/e/value"][sel]
        g = f["fields/g/value"][sel]  # [frame][y][x][d]
        L = f["fields"].attrs["L"]
        d = int(f["fields"].attrs["dimension"])

    def profile(idx):
        N = n[idx].sum(axis=(0, 1))
        E = (n[idx] * e[idx]).sum(axis=(0, 1))
        G = g[idx].sum(axis=(0, 1))
        u2 = (G ** 2).sum(axis=-1) / np.maximum(N, 1e-300) ** 2
        return N / (len(idx) * n.shape[1]), (2.0 / d) * (E / N - 0.5 * u2)

    nm, Tm = profile(np.arange(len(n)))
    # Standard errors from block means (frames are correlated over a block).
    parts = np.array_split(np.arange(len(n)), blocks)
    bn, bT = zip(*[profile(p) for p in parts])
    se_n = np.std(bn, axis=0, ddof=1) / np.sqrt(blocks)
    se_T = np.std(bT, axis=0, ddof=1) / np.sqrt(blocks)
    m = n.shape[2]
    edges = np.linspace(0.0, L, m + 1)
    return edges, nm, Tm, se_n, se_T, int(sel.sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", default=os.path.join(ROOT, "cases/walls/thermal_channel.toml"))
    ap.add_argument("--continuum",
                    default=os.path.join(ROOT, "cases/walls/thermal_channel_continuum.toml"))
    ap.add_argument("--granflow", default=os.path.join(ROOT, "build", "granflow"))
    ap.add_argument("--grids", default="8,16,32")
    ap.add_argument("--tau-steady", type=float, default=1000.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "wall_profiles"))
    ap.add_argument("--set-particles", action="append", default=[])
    ap.add_argument("--set-continuum", action="append", default=[])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--max-n-error", type=float, default=None)
    ap.add_argument("--max-T-error", type=float, default=None)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)

    ps = run(a.granflow, a.particles, os.path.join(a.out, "particles"), a.set_particles)
    N, L, alpha = ps["N"], ps["L"], ps["alpha"]
    with h5py.File(os.path.join(a.out, "particles", "particles.h5"), "r") as f:
        tw = list(f["parameters/wall_temperature"][:])
    edges, pn, pT, se_n, se_T, frames = particle_bins(
        os.path.join(a.out, "particles", "particles.h5"), a.tau_steady)
    phi_c = N * np.pi / 4 / ((L - 1.0) * L)
    common = ["system.L=%r" % (L - 1.0), "system.phi=%r" % phi_c,
              "system.epsilon=%r" % (1.0 - alpha),
              "boundary.wall_temperature=[%s]" % ",".join(repr(float(t)) for t in tw)]
    grids = [int(g) for g in a.grids.split(",")]
    results = {}
    for grid in grids:
        out = os.path.join(a.out, "continuum_%d" % grid)
        s = run(a.granflow, a.continuum, out,
                common + ["continuum.grid=[%d,4]" % grid] + a.set_continuum)
        results[grid] = (s, continuum_bins(os.path.join(out, "continuum.h5"), edges, 0.5))
    # The finest grid with the temperature jump the other way (the run's own effective scene
    # says which way it ran).
    with h5py.File(os.path.join(a.out, "continuum_%d" % grids[-1], "continuum.h5"), "r") as f:
        effective = f["parameters/scene_effective"][()]
    effective = effective.decode() if isinstance(effective, bytes) else str(effective)
    jump = bool(re.search(r"^\s*temperature_jump\s*=\s*true", effective, re.M))
    other = os.path.join(a.out, "continuum_%d_%s" % (grids[-1], "nojump" if jump else "jump"))
    so = run(a.granflow, a.continuum, other,
             common + ["continuum.grid=[%d,4]" % grids[-1]] + a.set_continuum +
             ["boundary.temperature_jump=%s" % ("false" if jump else "true")], may_fail=True)
    alt = None if isinstance(so, str) else continuum_bins(os.path.join(other, "continuum.h5"),
                                                           edges, 0.5)

    finest = results[grids[-1]][1]
    conv = []
    for grid in grids[:-1]:
        c = results[grid][1]
        fn = barycentric(c[2] - 0.5, c[3], finest[2] - 0.5)
        fT = barycentric(c[2] - 0.5, c[4], finest[2] - 0.5)
        conv.append((grid, np.max(np.abs(fn - finest[3])) / np.max(finest[3]),
                     np.max(np.abs(fT - finest[4])) / np.max(finest[4])))

    def errors(c):
        return (np.max(np.abs(c[0] - pn) / pn), np.sqrt(np.mean(((c[0] - pn) / pn) ** 2)),
                np.max(np.abs(c[1] - pT) / pT), np.sqrt(np.mean(((c[1] - pT) / pT) ** 2)))

    e_main = errors(finest)
    e_alt = errors(alt) if alt is not None else None
    centres = 0.5 * (edges[1:] + edges[:-1])
    with open(os.path.join(a.out, "profiles.csv"), "w") as f:
        f.write("x,n_particles,n_particles_se,n_continuum,n_continuum_other_jump,"
                "T_particles,T_particles_se,T_continuum,T_continuum_other_jump\n")
        for i in range(len(centres)):
            f.write("%g,%.6g,%.3g,%.6g,%.6g,%.6g,%.3g,%.6g,%.6g\n" % (
                centres[i], pn[i], se_n[i], finest[0][i], alt[0][i] if alt else np.nan, pT[i],
                se_T[i], finest[1][i], alt[1][i] if alt else np.nan))
    lab = "with" if jump else "without"
    olab = "without" if jump else "with"
    lines = [
        "# Channel between walls: particles against continuum",
        "",
        "Particles: %s (N = %d, L = %g, alpha = %g, walls T_w = %s), %d frames from tau = %g, "
        "%d bins across." % (os.path.relpath(a.particles, ROOT), N, L, alpha, tw, frames,
                             a.tau_steady, len(centres)),
        "Continuum: %s, channel L - 1 = %g wide at phi = %.5g (the centres' density), %s the "
        "temperature jump; grids %s." % (os.path.relpath(a.continuum, ROOT), L - 1, phi_c, lab,
                                         a.grids),
        "",
        "| continuum | max rel. n error | rms n | max rel. T error | rms T |",
        "|---|---|---|---|---|",
        "| grid %d, %s jump | %.3f | %.3f | %.3f | %.3f |" % ((grids[-1], lab) + e_main),
        ("| grid %d, %s jump | %.3f | %.3f | %.3f | %.3f |" % ((grids[-1], olab) + e_alt))
        if e_alt else "| grid %d, %s jump | stopped: %s | | | |" % (grids[-1], olab, so),
        "",
        "Particle standard errors (block means): n %.3f, T %.3f relative (largest over bins)."
        % (np.max(se_n / pn), np.max(se_T / pT)),
        "",
        "Continuum convergence (largest difference from grid %d, relative to the profile's "
        "maximum):" % grids[-1],
        "",
        "| grid | n | T | steps | seconds |",
        "|---|---|---|---|---|",
    ]
    for grid, en, eT in conv:
        s = results[grid][0]
        lines.append("| %d | %.2e | %.2e | %d | %.2f |" % (grid, en, eT, s["steps"], s["wall_seconds"]))
    s = results[grids[-1]][0]
    lines.append("| %d | (reference) | | %d | %.2f |" % (grids[-1], s["steps"], s["wall_seconds"]))
    lines += ["", "| x | n particles | n continuum | T particles | T continuum |",
              "|---|---|---|---|---|"]
    for i in range(len(centres)):
        lines.append("| %.1f | %.4f ± %.4f | %.4f | %.4f ± %.4f | %.4f |" % (
            centres[i], pn[i], se_n[i], finest[0][i], pT[i], se_T[i], finest[1][i]))
    lines.append("")
    lines.append("Particles: %.2f s; continuum at grid %d: %.2f s." % (
        ps["wall_seconds"], grids[-1], results[grids[-1]][0]["wall_seconds"]))
    report = "\n".join(lines) + "\n"
    with open(os.path.join(a.out, "report.md"), "w") as f:
        f.write(report)
    print(report)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for k, (p, se, idx, name) in enumerate([(pn, se_n, 3, "n (sigma^-2)"),
                                                (pT, se_T, 4, "T / T0")]):
            ax[k].errorbar(centres, p, yerr=2 * se, fmt="o", color="k", label="particles")
            for grid in grids:
                c = results[grid][1]
                ax[k].plot(c[2], c[idx], label="continuum %d" % grid)
            if alt is not None:
                ax[k].plot(alt[2], alt[idx], "--",
                           label="continuum %d, %s jump" % (grids[-1], olab))
            ax[k].set_xlabel("x (sigma)")
            ax[k].set_ylabel(name)
        ax[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "profiles.png"), dpi=120)
    except ImportError:
        print("wall_profiles: matplotlib missing, no plot", file=sys.stderr)
    if a.check:
        ok = True
        for (g1, n1, T1), (g2, n2, T2) in zip(conv, conv[1:]):
            if not (n2 < n1 and T2 < T1):
                print("CHECK FAILED: grid %d is not closer to grid %d than grid %d" % (g2, grids[-1], g1))
                ok = False
        if a.max_n_error is not None and e_main[0] > a.max_n_error:
            print("CHECK FAILED: n differs by %.3f > %.3f" % (e_main[0], a.max_n_error))
            ok = False
        if a.max_T_error is not None and e_main[2] > a.max_T_error:
            print("CHECK FAILED: T differs by %.3f > %.3f" % (e_main[2], a.max_T_error))
            ok = False
        sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
