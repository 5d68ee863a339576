#!/usr/bin/python3
"""The reference system's figures (cases/paper/hcs_fig1.toml: N = 20000, L = 253, eps = 1/40)
from both instruments, with ensembles and standard errors, and a report.md of the numbers.

    /usr/bin/python3 scripts/reference_figures.py [--out DIR] [--granflow EXE]
                                                  [--realisations R] [--quick]

Runs R coupled realisations (particles from the HCS, the continuum from their fields at
tau_0 = 40) and R particle realisations of the larger box L = 500 (same density), analyses
every member's field frames with `granflow analyze` (5 sigma correlation bins), and writes,
each PNG with the CSV behind it:
  energy.png      ln E/E(0) against tau with Haff's line, and tau against t with the HCS law
                  (no fitted parameter: t0 and the decay rate from the kinetic theory), and the
                  tau at which E leaves the Haff line by 5 %;
  correlations.png  G_nn, G_par, G_perp, G_ee (relative fluctuations: over E^p, p = 0, 1, 1, 2)
                  against r at tau = 82, 170, 220, 332;
  dispersion.png  the linear theory's z_mu(q)/gamma0 with its thresholds and q_m;
  xi.png          the vortex diameter xi(tau) with its error bar and a0 = xi/sqrt(nu t0 tau)
                  in both boxes;
  shear_transition.png  the transition to the shearing state of N = 5000, L = 126 at
                  eps = 0.1 and 0.01 (R particle realisations each): the detector's signal per
                  member, the transition tau over the ensemble, the flow before and after.
--quick: 2 realisations of the L = 253 system to tau = 220, no L = 500 box, the shear
transition at eps = 0.1 only (2 members to tau = 600); about a minute here. The validation
tests run it.
  correlations_fine.png  the same four functions at 0.2 sigma from the particles' snapshots
                  (pair sums by FFT of a fine binning);
  theory_tau40.png  S_perp(k) of N = 5000, L = 126, eps = 0.1 at tau = 40 against the noisy
                  linear theory grown from the particles' own tau = 0 spectrum;
and in xi.png the linear theory's own xi(tau) from its S_perp(k, tau).
"""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import warnings

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TAUS = [82.0, 170.0, 220.0, 332.0]
A0_WINDOWS = [(80.0, 225.0), (165.0, 405.0)]


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"reference_figures: {' '.join(cmd)} failed:\n{p.stderr.strip()}")
    return p.stdout


def mean_err(values):
    v = np.array([x for x in values if np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, 0
    err = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
    return float(v.mean()), float(err), len(v)


LARGE_SCENE = """# The hcs_fig1 gas in a box of L = 500 (same density), particles only.
[run]
kind = "particles"
tau_end = {tau_end}

[system]
dimension = 2
N = 78114
L = 500.0
epsilon = 0.025
seed = 1

[particles]
equilibration = 10.0
tc = 0.0

[observables]
series_dtau = 1.0
fields_tau = {fields_tau}
fields_grid = 100
fields_kernel = "cic"
"""


SHEAR_SCENE = """# N = 5000 disks, L = 126 (phi = 0.247), epsilon = {eps}: into the shearing state.
[run]
kind = "particles"
tau_end = {tau_end}

[system]
dimension = 2
N = 5000
L = 126.0
epsilon = {eps}
seed = 1

[particles]
equilibration = 10.0
tc = 1e-06

[observables]
series_dtau = 5.0
fields_tau = {fields_tau}
fields_grid = 42
fields_kernel = "cic"
"""


def box_modes(h5):
    """Per field frame of a particles.h5: tau, the flow energy and the energy of the transverse
    flow in the box's two lowest wavevector pairs, k = (2 pi/L)(+-1, 0) (flow along y, a band
    across x) and (0, +-1) (flow along x), all from the coarse-grained momentum density g over
    the mean density (mass-weighted, so that near-empty cells do not add their noise):
    E(k) = |g_perp(k)|^2 / (2 n_mean M^2), the flow energy the sum over k != 0."""
    out = []
    with h5py.File(h5, "r") as f:
        fl = f["fields"]
        taus = fl["tau"][()]
        n_all, g_all = fl["n/value"], fl["g/value"]
        for k, tau in enumerate(taus):
            n, g = n_all[k], g_all[k]  # g: [y][x][2]
            M = n.shape[0]
            scale = 1.0 / (2.0 * float(n.mean()) * M * M)
            gx, gy = np.fft.fft2(g[..., 0]), np.fft.fft2(g[..., 1])
            flow = scale * float((abs(gx) ** 2 + abs(gy) ** 2).sum() - abs(gx[0, 0]) ** 2
                                 - abs(gy[0, 0]) ** 2)
            band_x = scale * (abs(gy[0, 1]) ** 2 + abs(gy[0, -1]) ** 2)
            band_y = scale * (abs(gx[1, 0]) ** 2 + abs(gx[-1, 0]) ** 2)
            out.append((float(tau), flow, band_x, band_y))
    return out


SHARES = (0.5, 0.3)  # the detector's share of the flow energy: the definition, and a looser one


def shear_onset(modes, share, anisotropy=4.0, frames=3):
    """The first tau from which, for `frames` frames in a row, the box's lowest transverse
    pair in one direction holds more than `share` of the flow energy and `anisotropy` times
    what the other direction's pair holds: a shear band. A box-size vortex pair puts its
    energy into both directions alike
    (the anisotropy stays near 1), so it does not count. NaN when the run never gets there."""
    run_length = 0
    for i, (tau, flow, bx, by) in enumerate(modes):
        big, small = max(bx, by), min(bx, by)
        ok = flow > 0 and big / flow > share and big > anisotropy * max(small, 1e-300)
        run_length = run_length + 1 if ok else 0
        if run_length == frames:
            return modes[i - frames + 1][0]
    return math.nan


def fine_correlations(pos, vel, L, h, dr, r_max):
    """G_nn, G_par, G_perp, G_ee(r) of one snapshot from the particles themselves: positions
    binned on a grid of spacing h, pair sums by FFT (the self pairs taken out), in radial bins
    of dr up to r_max. Normalised as the coarse-grained ones (docs/physics.md section 3):
    G_nn = g(r) - 1, G_ab = sum_{i != j} v_ia v_jb / (N n T A(r)) projected along and across r,
    G_ee the same with (v^2 - <v^2>)/2 over T^2; A(r) the bin's area."""
    N, d = pos.shape
    M = int(round(L / h))
    h = L / M
    v = vel - vel.mean(axis=0)
    T = float((v * v).sum()) / (N * d)
    de = 0.5 * ((v * v).sum(axis=1) - (v * v).sum(axis=1).mean())
    idx = np.floor(pos / h).astype(np.int64) % M
    flat = idx[:, 1] * M + idx[:, 0]

    def field(w):
        return np.bincount(flat, weights=w, minlength=M * M).reshape(M, M)

    fields = {"n": field(np.ones(N)), "x": field(v[:, 0]), "y": field(v[:, 1]), "e": field(de)}
    spec = {k: np.fft.rfft2(f) for k, f in fields.items()}

    def pairs(a, b, self_sum):
        c = np.fft.irfft2(spec[a] * np.conj(spec[b]), s=(M, M))
        c[0, 0] -= self_sum  # a particle with itself (r = 0 only)
        return c

    C = {"nn": pairs("n", "n", N), "xx": pairs("x", "x", float((v[:, 0] ** 2).sum())),
         "yy": pairs("y", "y", float((v[:, 1] ** 2).sum())),
         "xy": pairs("x", "y", float((v[:, 0] * v[:, 1]).sum())),
         "ee": pairs("e", "e", float((de * de).sum()))}
    shift = np.fft.fftfreq(M, 1.0 / M) * h  # displacement of each grid offset
    DX, DY = np.meshgrid(shift, shift)  # [y][x]
    R = np.hypot(DX, DY)
    keep = (R > 0) & (R < r_max)
    b = (R[keep] / dr).astype(np.int64)
    nb = int(r_max / dr)
    count = np.bincount(b, minlength=nb)[:nb].astype(float)
    area = count * h * h
    n = N / L**2
    with np.errstate(invalid="ignore", divide="ignore"):
        rx, ry = DX[keep] / R[keep], DY[keep] / R[keep]
        along = rx * rx * C["xx"][keep] + ry * ry * C["yy"][keep] + 2 * rx * ry * C["xy"][keep]
        across = C["xx"][keep] + C["yy"][keep] - along

        def radial(values, scale):
            return np.bincount(b, weights=values, minlength=nb)[:nb] / (N * n * area * scale)

        out = {"r": (np.arange(nb) + 0.5) * dr, "G_nn": radial(C["nn"][keep], 1.0) - 1.0,
               "G_par": radial(along, T), "G_perp": radial(across, T),
               "G_ee": radial(C["ee"][keep], T * T)}
    return out


THEORY_SCENE = """# N = 5000 disks in L = 126, epsilon = 0.1, from equilibrium to tau = 40 (linear).
[run]
kind = "particles"
tau_end = 40.0

[system]
dimension = 2
N = 5000
L = 126.0
epsilon = 0.1
seed = 1

[particles]
equilibration = 10.0

[observables]
series_dtau = 5.0
fields_tau = [0.0, 40.0]
fields_grid = 32
fields_kernel = "cic"
"""


def linear_xi(L, gamma0, nu_hat, tau, dr=1.0, M=256):
    """The linear theory's own vortex diameter: the first minimum of G_perp(r) from its
    transverse spectrum alone, S_perp(k, tau) = [k^2 - k_perp^2 e^{2 z tau}]/(k^2 - k_perp^2)
    (equilibrium-like noise, z = gamma0 - nu t0 k^2) less its tau = 0 value, on the box's own
    wavevectors: the velocity tensor (delta - k k/k^2) S_perp transformed back on an M^2 grid
    and binned in r."""
    k1 = 2 * math.pi / L * np.fft.fftfreq(M, 1.0 / M)
    KX, KY = np.meshgrid(k1, k1)
    K2 = KX**2 + KY**2
    kp2 = gamma0 / nu_hat
    with np.errstate(invalid="ignore", divide="ignore"):
        z = gamma0 - nu_hat * K2
        S = np.where(np.abs(K2 - kp2) > 1e-14, (K2 - kp2 * np.exp(2 * z * tau)) / (K2 - kp2),
                     1 + 2 * gamma0 * tau)
        # Less the equilibrium part S_eq = 1: white, it only adds a delta at r = 0 (on a grid,
        # ringing at the cell scale that would pass for a minimum).
        S = S - 1.0
        S[0, 0] = 0.0
        P = {"xx": S * (1 - KX * KX / np.where(K2 > 0, K2, 1)),
             "yy": S * (1 - KY * KY / np.where(K2 > 0, K2, 1)),
             "xy": -S * KX * KY / np.where(K2 > 0, K2, 1)}
    C = {k_: np.real(np.fft.ifft2(v)) for k_, v in P.items()}
    h = L / M
    shift = np.fft.fftfreq(M, 1.0 / M) * h
    DX, DY = np.meshgrid(shift, shift)
    R = np.hypot(DX, DY)
    keep = (R > 0) & (R < L / 2)
    rx, ry = DX[keep] / R[keep], DY[keep] / R[keep]
    along = rx * rx * C["xx"][keep] + ry * ry * C["yy"][keep] + 2 * rx * ry * C["xy"][keep]
    perp = C["xx"][keep] + C["yy"][keep] - along
    b = (R[keep] / dr).astype(np.int64)
    cnt = np.bincount(b)
    ok = cnt > 0
    g = np.bincount(b, weights=perp)[ok] / cnt[ok]
    r = (np.bincount(b, weights=R[keep])[ok] / cnt[ok])
    # The first local minimum below zero, refined by a parabola through it and its neighbours.
    for i in range(1, len(g) - 1):
        if g[i] < 0 and g[i] <= g[i - 1] and g[i] <= g[i + 1]:
            A = np.polyfit(r[i - 1:i + 2], g[i - 1:i + 2], 2)
            return float(-A[1] / (2 * A[0])) if A[0] > 0 else float(r[i])
    return math.nan


def dispersion(exe, directory, N, L, alpha, *extra, plot=False):
    """`granflow dispersion --json` for N disks in a box of side L at restitution alpha, its
    CSV (and with plot its figure) in `directory`."""
    return json.loads(run([exe, "dispersion", "--dim", "2", "--phi", str(math.pi / 4 * N / L**2),
                           "--alpha", str(alpha), "--L", f"{L:g}", "--json", "--quiet",
                           "--out", directory] + ([] if plot else ["--no-plot"]) + list(extra)))


def ensemble(exe, out, name, scene, sets, realisations, reuse):
    """Runs the ensemble into OUT/NAME (replacing what an earlier run left there), or with
    --reuse takes the members a complete earlier run left."""
    d = os.path.join(out, name)
    if not (reuse and os.path.exists(os.path.join(d, "summary.json"))):
        if os.path.isdir(d):
            shutil.rmtree(d)
        cmd = [exe, "run", scene, "--out", d,
               "--quiet", "--set", f"run.realisations={realisations}"]
        for s in sets:
            cmd += ["--set", s]
        run(cmd)
    return sorted(os.path.join(d, m) for m in os.listdir(d) if m.startswith("r0"))


def analyse(exe, h5):
    """Frames of one file: tau -> {xi, xi_error, G_* arrays, r}."""
    d = os.path.join(os.path.dirname(h5), "analysis_5sigma")
    if not os.path.exists(os.path.join(d, "analysis.h5")) or (
            os.path.getmtime(os.path.join(d, "analysis.h5")) < os.path.getmtime(h5)):
        run([exe, "analyze", h5, "--bin", "5", "--out", d, "--quiet"])
    frames = {}
    with h5py.File(os.path.join(d, "analysis.h5"), "r") as f:
        for k in f["frames"]:
            g = f["frames"][k]
            a = {key: g.attrs[key] for key in g.attrs}
            for key in ("r", "G_nn", "G_ee", "G_par", "G_perp", "k", "S_nn", "S_par", "S_perp"):
                a[key] = g[key][()]
            frames[round(float(a["tau"]))] = a
    return frames


def series(h5, kind):
    """(tau, t, ln E/E0) series of one member's particles or continuum."""
    with h5py.File(h5, "r") as f:
        o = f["observables"]
        if kind == "particles":
            return (o["tau/value"][()], o["ln_energy_ratio/time"][()],
                    o["ln_energy_ratio/value"][()])
        return (o["ln_energy_ratio/tau"][()], o["time/value"][()], o["ln_energy_ratio/value"][()])


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "figures"))
    ap.add_argument("--granflow", default=os.path.join(ROOT, "build", "granflow"))
    ap.add_argument("--realisations", type=int, default=8)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reuse", action="store_true",
                    help="take the ensembles a complete earlier run left in --out")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless the particles follow the kinetic theory's HCS while "
                         "the gas is homogeneous (E within 1 %% of Haff to tau = 40, tau(t) "
                         "within 1 %% of the HCS law while E is within 5 %%)")
    a = ap.parse_args()
    exe, out = a.granflow, a.out
    R = 2 if a.quick else a.realisations
    if R < 2:
        sys.exit("reference_figures: --realisations must be at least 2 (standard errors)")
    tau_end = 220.0 if a.quick else 400.0
    taus = [t for t in TAUS if t <= tau_end]
    os.makedirs(out, exist_ok=True)

    theory = dispersion(exe, os.path.join(out, "dispersion"), 20000, 253.0, 1 - 0.025, plot=True)
    nu_hat, t0 = theory["nu_hat"], theory["t0"]
    frame_list = [0.0, 40.0] + taus + ([tau_end] if tau_end not in taus else [])
    frames_tau = "[" + ",".join(str(t) for t in frame_list) + "]"
    common = [f"run.tau_end={tau_end}", f"observables.fields_tau={frames_tau}",
              "observables.histogram_tau=[0.0]",
              "observables.snapshot_tau=[" + ",".join(f"{t:g}" for t in taus) + "]"]
    members = ensemble(exe, out, "L253", os.path.join(ROOT, "cases/paper/hcs_fig1.toml"), common,
                       R, a.reuse)
    large = []
    if not a.quick:
        scene = os.path.join(out, "L500.toml")
        with open(scene, "w") as f:
            f.write(LARGE_SCENE.format(tau_end=tau_end, fields_tau=frames_tau))
        large = ensemble(exe, out, "L500", scene, [], R, a.reuse)

    # Per member: series and frames of each instrument.
    data = {"particles": [], "continuum": []}
    for m in members:
        for kind in data:
            h5 = os.path.join(m, kind, kind + ".h5")
            data[kind].append((series(h5, kind), analyse(exe, h5)))
    big = [analyse(exe, os.path.join(m, "particles.h5")) for m in large]

    # The Haff line: the decay rate per collision from any member's analysis (E over Haff).
    f0 = data["particles"][0][1]
    some = next(t for t in sorted(f0) if t > 0)
    rate = (math.log(f0[some]["haff_ratio"]) - math.log(f0[some]["energy_ratio"])) / some

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    report = ["# Reference figures (hcs_fig1: N = 20000, L = 253, eps = 0.025)", "",
              f"{R} coupled realisations to tau = {tau_end:g} (continuum from tau_0 = 40)"
              + ("" if a.quick else f"; {R} particle realisations of L = 500 (N = 78114)")
              + ". Mean ± standard error over the realisations.", ""]

    # 1. Energy and clock.
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    grid_tau = np.linspace(0, tau_end, 401)
    haff_mean = {}
    rows = []
    leave = {"particles": [], "continuum": []}
    for kind, style in (("particles", "-"), ("continuum", "--")):
        lnE = []
        for (tau, t, le), _ in data[kind]:
            lnE.append(np.interp(grid_tau, tau, le, left=np.nan, right=np.nan))
            over = np.where(np.exp(le + rate * tau) > 1.05)[0]
            leave[kind].append(float(tau[over[0]]) if len(over) else math.nan)
        lnE = np.array(lnE)
        m, e = np.nanmean(lnE, axis=0), np.nanstd(lnE, axis=0, ddof=1) / math.sqrt(R)
        ax[0].plot(grid_tau, m, style, label=kind)
        ax[0].fill_between(grid_tau, m - e, m + e, alpha=0.3)
        haff_mean[kind] = np.exp(m + rate * grid_tau)
        ax[1].plot(grid_tau, haff_mean[kind], style, label=kind)
        ax[1].fill_between(grid_tau, np.exp(m - e + rate * grid_tau),
                           np.exp(m + e + rate * grid_tau), alpha=0.3)
        rows += [[kind, f"{x:.6g}", f"{y:.8g}", f"{z:.3g}"] for x, y, z in zip(grid_tau, m, e)]
    ax[0].plot(grid_tau, -rate * grid_tau, "k:", label="Haff")
    ax[0].set(xlabel="tau", ylabel="ln E/E(0)")
    ax[0].legend()
    ax[1].axhline(1.05, color="k", ls=":", label="5 % above Haff")
    ax[1].set(xlabel="tau", ylabel="E / E_Haff")
    ax[1].legend()
    write_csv(os.path.join(out, "energy.csv"), ["source", "tau", "ln_energy_ratio", "error"], rows)
    t_end = max(s[0][1][-1] for s in data["particles"])
    t_grid = np.linspace(0, t_end, 401)
    taus_t = np.array([np.interp(t_grid, s[0][1], s[0][0]) for s in data["particles"]])
    law = 2 / rate * np.log1p(rate * t_grid / (2 * t0))
    ax[2].plot(t_grid, taus_t.mean(axis=0), label="particles")
    ax[2].plot(t_grid, law, "k:", label="HCS law")
    ax[2].set(xlabel="t", ylabel="tau")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "energy.png"), dpi=110)
    plt.close(fig)
    write_csv(os.path.join(out, "tau_t.csv"), ["t", "tau_particles", "tau_hcs_law"],
              [[f"{x:.6g}", f"{y:.6g}", f"{2 / rate * math.log1p(rate * x / (2 * t0)):.6g}"]
               for x, y in zip(t_grid, taus_t.mean(axis=0))])
    # The HCS checks: independent numbers (kinetic theory), no fitted parameter.
    early = grid_tau <= 40.0
    hcs_energy = float(np.max(np.abs(haff_mean["particles"][early] - 1.0)))
    tau_mean = taus_t.mean(axis=0)
    first_leave = mean_err(leave["particles"])[0]
    within = (tau_mean <= first_leave) & (t_grid > 0)
    hcs_clock = (float(np.max(np.abs(tau_mean[within] / law[within] - 1.0)))
                 if within.any() else math.nan)
    report += ["## Energy", "",
               f"Haff's line: ln E/E(0) = -{rate:.6g} tau (kinetic theory with the Sonine "
               f"correction); HCS law tau(t) = (2/r) ln(1 + r t/(2 t0)) with t0 = {t0:.6g}.", "",
               "| instrument | tau where E first exceeds the Haff line by 5 % |", "|---|---|"]
    for kind in leave:
        m, e, n = mean_err(leave[kind])
        report.append(f"| {kind} | {m:.1f} ± {e:.1f} ({n} of {R}) |")
    report += ["", "While the gas is homogeneous the particles follow the kinetic theory: "
               f"E within "
               f"{100 * hcs_energy:.2f} % of the Haff line to tau = 40, tau(t) within "
               f"{100 * hcs_clock:.2f} % of the HCS law until E leaves it by 5 %.", ""]

    # 2. Correlations at the reference tau.
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    rows = []
    for p, name in enumerate(("G_nn", "G_par", "G_perp", "G_ee")):
        axis = ax[p // 2][p % 2]
        for i, tau in enumerate(taus):
            for kind, style in (("particles", "-"), ("continuum", "--")):
                curves = [fr[round(tau)][name] for _, fr in data[kind] if round(tau) in fr]
                if not curves:
                    continue
                r = data[kind][0][1][round(tau)]["r"]
                c = np.array(curves)
                m, e = c.mean(axis=0), c.std(axis=0, ddof=1) / math.sqrt(len(c))
                axis.errorbar(r, m, yerr=e, fmt=style, color=f"C{i}", capsize=2,
                              label=f"{kind} tau={tau:g}" if p == 0 else None)
                rows += [[kind, name, f"{tau:g}", f"{x:.6g}", f"{y:.6g}", f"{z:.3g}"]
                         for x, y, z in zip(r, m, e)]
        axis.axhline(0, color="k", lw=0.5)
        axis.set(xlabel="r (sigma)", ylabel=name, xlim=(0, 126.5))
    ax[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "correlations.png"), dpi=110)
    plt.close(fig)
    write_csv(os.path.join(out, "correlations.csv"),
              ["source", "function", "tau", "r", "mean", "error"], rows)

    # 2b. The same at 0.2 sigma from the particles' snapshots, where the cells hide the
    # short-range structure (contact peak, excluded volume).
    h_fine = 0.2 if a.quick else 0.1
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    rows = []
    fine_checks = []
    for i, tau in enumerate(taus):
        per = []
        for m in members:
            with h5py.File(os.path.join(m, "particles", "particles.h5"), "r") as f:
                st = f["observables/snapshot_tau/value"][()]
                k = int(np.argmin(abs(st - tau)))
                if abs(st[k] - tau) > 1.0:
                    continue
                per.append(fine_correlations(f["particles/all/position/value"][k],
                                             f["particles/all/velocity/value"][k],
                                             float(f["parameters"].attrs["L"]), h_fine, 0.2, 30.0))
        if not per:
            continue
        r_f = per[0]["r"]
        g_nn = np.nanmean(np.array([x["G_nn"] for x in per]), axis=0)
        core = g_nn[(r_f < 0.6) & np.isfinite(g_nn)]  # bins with grid offsets in them
        inside = float(np.max(np.abs(core + 1.0))) if len(core) else math.nan
        far = float(np.mean(g_nn[(r_f > 20) & (r_f < 30)]))
        near = np.where((r_f > 0.8) & (r_f < 2.0))[0]
        first = int(near[np.nanargmax(g_nn[near])])
        fine_checks.append((tau, inside, far, r_f[first], g_nn[first]))
        for p, name in enumerate(("G_nn", "G_par", "G_perp", "G_ee")):
            c = np.array([x[name] for x in per])
            mval = np.nanmean(c, axis=0)
            err = np.nanstd(c, axis=0, ddof=1) / math.sqrt(len(c))
            axis = ax[p // 2][p % 2]
            axis.plot(per[0]["r"], mval, color=f"C{i}", lw=1, label=f"tau={tau:g}")
            axis.fill_between(per[0]["r"], mval - err, mval + err, color=f"C{i}", alpha=0.3)
            axis.set(xlabel="r (sigma)", ylabel=name + " (particles, 0.2 sigma bins)")
            rows += [[name, f"{tau:g}", f"{x:.4g}", f"{y:.6g}", f"{z:.3g}"]
                     for x, y, z in zip(per[0]["r"], mval, err)]
    for x in ax.flat:
        x.axhline(0, color="k", lw=0.5)
    ax[0][0].legend(fontsize=8)
    ax[0][0].set_ylim(-1.2, 3.0)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "correlations_fine.png"), dpi=110)
    plt.close(fig)
    write_csv(os.path.join(out, "correlations_fine.csv"),
              ["function", "tau", "r", "mean", "error"], rows)
    report += ["## Pair correlations at 0.2 sigma (particles)", "",
               f"From the snapshots binned on {h_fine:g} sigma cells (correlations_fine.png). "
               "Inside the excluded volume G_nn = -1; far away it vanishes; the contact peak is "
               "the largest bin within 0.8-2 sigma (Henderson's chi(phi) - 1 = "
               f"{(1 - 7 * 0.2454 / 16) / (1 - 0.2454) ** 2 - 1:.3f} at contact; bins and the "
               "grid's pair displacements spread it).", "",
               "| tau | max abs(G_nn + 1), r < 0.6 | mean G_nn, 20-30 sigma | contact peak (bin) |",
               "|---|---|---|---|"]
    report += [f"| {t:g} | {i_:.2g} | {f_:.2g} | G_nn({r_:.1f}) = {g_:.3f} |"
               for t, i_, f_, r_, g_ in fine_checks]
    report.append("")

    # 5. Vortex diameter and a0.
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    rows = []
    report += ["## Vortex diameter", "",
               f"a0 = xi/sqrt(nu t0 tau), nu t0/sigma^2 = {nu_hat:.6g} (elastic Enskog at t = 0).",
               "", "| box | instrument | tau | xi (sigma) | a0 | members with a minimum |",
               "|---|---|---|---|---|---|"]
    boxes = [("L = 253", "particles", [fr for _, fr in data["particles"]]),
             ("L = 253", "continuum", [fr for _, fr in data["continuum"]])]
    if big:
        boxes.append(("L = 500", "particles", big))
    fits = []
    for i, (box, kind, frs) in enumerate(boxes):
        ts = sorted(set().union(*[set(fr) for fr in frs]))
        ts = [t for t in ts if t > 0]
        xs, es, a0s = [], [], []
        for tau in ts:
            m, e, n = mean_err([fr[tau]["xi"] for fr in frs if tau in fr])
            xs.append(m)
            es.append(e)
            a0 = m / math.sqrt(nu_hat * tau)
            a0s.append(a0)
            rows.append([box, kind, tau, f"{m:.6g}", f"{e:.3g}", f"{a0:.4g}", n])
            if n:
                report.append(f"| {box} | {kind} | {tau} | {m:.1f} ± {e:.1f} | "
                              f"{a0:.2f} ± {e / math.sqrt(nu_hat * tau):.2f} | "
                              f"{n} of {len(frs)} |")
        ax[0].errorbar(ts, xs, yerr=es, fmt="o-" if kind == "particles" else "s--", capsize=3,
                       label=f"{kind} {box}")
        ax[1].errorbar(ts, a0s, yerr=[e / math.sqrt(nu_hat * t) for e, t in zip(es, ts)],
                       fmt="o-" if kind == "particles" else "s--", capsize=3,
                       label=f"{kind} {box}")
        # a0 over tau windows: xi = a0 sqrt(nu t0 tau) by least squares weighted with the
        # standard errors, its error from the weights.
        for lo, hi in A0_WINDOWS:
            sel = [(math.sqrt(nu_hat * t), x, e) for t, x, e in zip(ts, xs, es)
                   if lo <= t <= hi and np.isfinite(x) and np.isfinite(e) and e > 0]
            if len(sel) >= 2:
                w = [1 / e**2 for _, _, e in sel]
                sxx = sum(wi * x * x for wi, (x, _, _) in zip(w, sel))
                fit = sum(wi * x * y for wi, (x, y, _) in zip(w, sel)) / sxx
                fits.append(f"| {box} | {kind} | {lo:g}-{hi:g} | {fit:.2f} ± "
                            f"{1 / math.sqrt(sxx):.2f} | {len(sel)} |")
    # The linear theory's own minimum (no noise beyond the equilibrium-like one, no fit).
    g0_253 = theory["gamma0"]
    t_lin = sorted({t for _, fr in data["particles"] for t in fr if t > 0})
    x_lin = [linear_xi(253.0, g0_253, nu_hat, t) for t in t_lin]
    ax[0].plot(t_lin, x_lin, "k:", label="linear theory L = 253")
    ax[1].plot(t_lin, [x / math.sqrt(nu_hat * t) for x, t in zip(x_lin, t_lin)], "k:",
               label="linear theory L = 253")
    fits.append("")
    fits.append("The linear theory's own minimum of G_perp (from its S_perp(k, tau) on the "
                "box's wavevectors, equilibrium-like noise): " +
                ", ".join(f"tau = {t}: xi = {x:.1f} (a0 = {x / math.sqrt(nu_hat * t):.2f})"
                          for t, x in zip(t_lin, x_lin)) + ".")
    ax[0].set(xlabel="tau", ylabel="xi (sigma)")
    ax[1].set(xlabel="tau", ylabel="a0 = xi / sqrt(nu t0 tau)")
    for x in ax:
        x.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "xi.png"), dpi=110)
    plt.close(fig)
    report += ["", "a0 fitted over tau windows (xi = a0 sqrt(nu t0 tau), weighted least squares):",
               "", "| box | instrument | tau window | a0 | frames |", "|---|---|---|---|---|"]
    report += fits
    write_csv(os.path.join(out, "xi.csv"),
              ["box", "source", "tau", "xi", "xi_error", "a0", "members"], rows)

    # 4. The linear theory against the particles at tau = 40 (N = 5000, L = 126, eps = 0.1):
    # each shell of S_perp grows from the particles' own tau = 0 spectrum (equilibrium
    # statistics, with the coarse-graining kernel in it) as the noisy linear theory of section
    # 5 says, S(k, tau) = S(k, 0) [k^2 - k_perp^2 e^{2 z_perp tau}]/(k^2 - k_perp^2) with
    # z_perp = gamma0 - nu t0 k^2: no fitted parameter.
    scene = os.path.join(out, "theory_eps0.1.toml")
    with open(scene, "w") as f:
        f.write(THEORY_SCENE)
    R4 = 4 if a.quick else 4 * R
    mem4 = ensemble(exe, out, "theory_eps0.1", scene, [], R4, a.reuse)
    # The theory with the elastic Enskog transport (the default) and with Garzo-Dufty's
    # inelastic coefficients (their mu term drives heat down density gradients), each with the
    # equilibrium-like noise, and Garzo-Dufty's with the particles' measured stress noise
    # (--noise granular, physics::measured_stress_noise_ratio).
    transports = [("elastic Enskog", "elastic_enskog", "landau_lifshitz"),
                  ("Garzo-Dufty", "garzo_dufty", "landau_lifshitz"),
                  ("Garzo-Dufty, granular noise", "garzo_dufty", "granular")]
    ratios = {}
    for label, tr, noise in transports:
        lt = dispersion(exe, os.path.join(out, "dispersion_L126"), 5000, 126.0, 0.9,
                        "--transport", tr, "--spectra-tau", "40", "--shells", "16",
                        "--noise", noise)
        ratios[label] = {"S_nn": np.array(lt["noisy_spectra"]["nn"]),
                         "S_par": np.array(lt["noisy_spectra"]["par"]),
                         "S_perp": np.array(lt["noisy_spectra"]["perp"])}
        if tr == "elastic_enskog":
            kp = lt["q_perp_star"] * math.sqrt(lt["gamma0"])
    spectra = {key: ([], []) for key in ("S_nn", "S_par", "S_perp")}
    for m in mem4:
        fr = analyse(exe, os.path.join(m, "particles.h5"))
        for key in spectra:
            spectra[key][0].append(fr[0][key])
            spectra[key][1].append(fr[40][key])
        kk = fr[0]["k"]
    fig, ax = plt.subplots(2, 3, figsize=(15, 8))
    rows = []
    report += ["## Linear theory against the particles at tau = 40 (N = 5000, L = 126, "
               "eps = 0.1)", "",
               f"{len(mem4)} realisations. Each shell grows from the particles' own tau = 0 "
               "spectrum (equilibrium statistics, with the coarse-graining kernel in it) by "
               "the noisy linear theory's ratio S(k, 40)/S_eq (LinearTheory::noisy_spectra: the "
               "noise that holds the elastic gas at equilibrium drives the cooling one; "
               f"k_perp = {kp:.4f}/sigma), with the elastic Enskog transport and with "
               "Garzo-Dufty's, and with Garzo-Dufty's and the particles' measured stress noise "
               "(granular). No fitted parameter. Residuals in standard errors of both "
               "ensembles (theory_tau40.png, .csv):", "",
               "| function | transport | bins within 2 SE | mean residual | largest residual |",
               "|---|---|---|---|---|"]
    theory_k = {label: {} for label in ratios}
    for col, key in enumerate(("S_nn", "S_par", "S_perp")):
        s0, s1 = np.array(spectra[key][0]), np.array(spectra[key][1])
        m0, m1 = s0.mean(axis=0), s1.mean(axis=0)
        e0 = s0.std(axis=0, ddof=1) / math.sqrt(len(s0))
        e1 = s1.std(axis=0, ddof=1) / math.sqrt(len(s1))
        ax[0][col].errorbar(kk, m1, yerr=e1, fmt="o", ms=3, capsize=2, label="particles tau = 40")
        for t_i, (label, growth) in enumerate(ratios.items()):
            th = m0 * growth[key]
            theory_k[label][key] = growth[key]
            err = np.sqrt(e1**2 + (e0 * growth[key]) ** 2)
            res = (m1 - th) / err
            ax[0][col].plot(kk, th, "-" if t_i == 0 else "--", label=f"theory, {label}")
            rows += [[key, label, f"{a_:.6g}", f"{b_:.6g}", f"{c_:.6g}", f"{d_:.3g}",
                      f"{e_:.6g}", f"{f_:.3g}"]
                     for a_, b_, c_, d_, e_, f_ in zip(kk, m0, m1, e1, th, res)]
            ok = np.isfinite(res)
            report.append(f"| {key}(k) | {label} | {int((abs(res[ok]) < 2).sum())} of "
                          f"{int(ok.sum())} | {res[ok].mean():+.2f} | "
                          f"{res[ok][np.argmax(abs(res[ok]))]:+.2f} |")
        ax[0][col].plot(kk, m0, ":", label="particles tau = 0")
        ax[0][col].axvline(kp, color="k", lw=0.5)
        ax[0][col].set(xlabel="k (1/sigma)", ylabel=key, xscale="log")
        ax[0][col].legend(fontsize=7)
    # G_par(r), G_perp(r): G_ab(r) = (1/N) sum_k S_ab(k) e^{ik.r} over the grid's modes (the
    # analysis' normalisations), the tensor S_par k k + S_perp (1 - k k) per mode from its
    # shell. The particles' tau = 40 shells go through the same sum, so that the comparison
    # sees the theory and not the shell averaging (the direct G of the analysis is drawn too).
    M, Lb, N4 = 32, 126.0, 5000
    k1 = 2 * math.pi / Lb
    f1 = np.fft.fftfreq(M, 1.0 / M)
    KX, KY = np.meshgrid(f1 * k1, f1 * k1)
    shell = np.rint(np.hypot(KX, KY) / k1).astype(int)
    inside = (shell >= 1) & (shell <= len(kk))
    idx = np.clip(shell - 1, 0, len(kk) - 1)
    K2 = np.where(KX**2 + KY**2 > 0, KX**2 + KY**2, 1.0)
    h = Lb / M
    X, Y = np.meshgrid(f1 * h, f1 * h)
    R = np.hypot(X, Y)
    rb = (R / 5.0).astype(int)
    cnt = np.bincount(rb.ravel())
    r_mean = np.bincount(rb.ravel(), weights=R.ravel()) / np.maximum(cnt, 1)

    def g_of_r(s_par, s_perp):
        sp, st = np.where(inside, s_par[idx], 0), np.where(inside, s_perp[idx], 0)
        C = {"xx": sp * KX * KX / K2 + st * (1 - KX * KX / K2),
             "yy": sp * KY * KY / K2 + st * (1 - KY * KY / K2),
             "xy": (sp - st) * KX * KY / K2}
        c = {key: np.real(np.fft.ifft2(v)) * M * M / N4 for key, v in C.items()}
        with np.errstate(invalid="ignore", divide="ignore"):
            rx, ry = np.where(R > 0, X / R, 0), np.where(R > 0, Y / R, 0)
        along = rx * rx * c["xx"] + ry * ry * c["yy"] + 2 * rx * ry * c["xy"]
        across = c["xx"] + c["yy"] - along
        return (np.bincount(rb.ravel(), weights=along.ravel()) / np.maximum(cnt, 1),
                np.bincount(rb.ravel(), weights=across.ravel()) / np.maximum(cnt, 1))

    per_member = [g_of_r(p_, q_) for p_, q_ in zip(spectra["S_par"][1], spectra["S_perp"][1])]
    p0 = np.array(spectra["S_par"][0]).mean(axis=0)
    q0 = np.array(spectra["S_perp"][0]).mean(axis=0)
    g_th = {label: g_of_r(p0 * t_["S_par"], q0 * t_["S_perp"]) for label, t_ in theory_k.items()}
    far = (r_mean > 2.0) & (r_mean < Lb / 2)
    for col, (name, which) in enumerate((("G_par", 0), ("G_perp", 1))):
        gm = np.array([x[which] for x in per_member])
        mean, err = gm.mean(axis=0), gm.std(axis=0, ddof=1) / math.sqrt(len(gm))
        direct = np.array([analyse(exe, os.path.join(m_, "particles.h5"))[40][name]
                           for m_ in mem4]).mean(axis=0)
        rd = analyse(exe, os.path.join(mem4[0], "particles.h5"))[40]["r"]
        ax[1][col].errorbar(r_mean[far], mean[far], yerr=err[far], fmt="o", ms=3, capsize=2,
                            label="particles tau = 40 (from their shells)")
        ax[1][col].plot(rd, direct, "x", ms=4, label="particles tau = 40 (direct)")
        for t_i, (label, g_t) in enumerate(g_th.items()):
            res = (mean - g_t[which]) / err
            ax[1][col].plot(r_mean[far], g_t[which][far], "-" if t_i == 0 else "--",
                            label=f"theory, {label}")
            rows += [[name, label, f"{a_:.6g}", "", f"{b_:.6g}", f"{c_:.3g}", f"{d_:.6g}",
                      f"{e_:.3g}"]
                     for a_, b_, c_, d_, e_ in zip(r_mean[far], mean[far], err[far],
                                                    g_t[which][far], res[far])]
            r_ = res[far]
            report.append(f"| {name}(r), 5 sigma bins beyond 2 sigma | {label} | "
                          f"{int((abs(r_) < 2).sum())} of {len(r_)} | {r_.mean():+.2f} | "
                          f"{r_[np.argmax(abs(r_))]:+.2f} |")
        ax[1][col].axhline(0, color="k", lw=0.5)
        ax[1][col].set(xlabel="r (sigma)", ylabel=name, xlim=(0, Lb / 2))
        ax[1][col].legend(fontsize=7)
    ax[1][2].axis("off")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "theory_tau40.png"), dpi=110)
    plt.close(fig)
    write_csv(os.path.join(out, "theory_tau40.csv"),
              ["function", "transport", "k_or_r", "particles_tau0", "particles_tau40", "error",
               "theory", "residual_over_error"], rows)
    report.append("")

    # 6. The transition to the shearing state (N = 5000, L = 126).
    report += ["", "## Transition to the shearing state (N = 5000, L = 126)", "",
               "Detected as the first of three frames in a row (10 tau apart) in which the "
               "transverse momentum of the box's lowest wavevector pair in one direction holds "
               "four times the energy of the other direction's (a box-size vortex pair fills "
               "both alike) and more than a share s of the flow energy (mass-weighted, from the "
               "coarse-grained momentum on 3 sigma cells). The tau depends on s; both values "
               "are given. Paper's estimate tau_tr = L^2/(64 nu t0).", "",
               "| epsilon | s | transition tau (mean ± SE) | members that reached it | "
               "each member | estimate |", "|---|---|---|---|---|---|"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    rows = []
    shear_runs = [(0.1, 600.0 if a.quick else 1500.0, 2 if a.quick else R)]
    if not a.quick:
        shear_runs.append((0.01, 4000.0, R))
    for j, (eps, end, members_n) in enumerate(shear_runs):
        scene = os.path.join(out, f"shear_eps{eps:g}.toml")
        ft = "[" + ",".join(f"{10.0 * i:g}" for i in range(int(end / 10) + 1)) + "]"
        with open(scene, "w") as f:
            f.write(SHEAR_SCENE.format(eps=eps, tau_end=end, fields_tau=ft))
        mem = ensemble(exe, out, f"shear_eps{eps:g}", scene, [], members_n, a.reuse)
        est = dispersion(exe, os.path.join(out, "dispersion_L126"), 5000, 126.0, 1 - eps)["tau_tr"]
        onsets = {sh: [] for sh in SHARES}
        for i, m in enumerate(mem):
            modes = box_modes(os.path.join(m, "particles.h5"))
            for sh in SHARES:
                onsets[sh].append(shear_onset(modes, sh))
            t = np.array([x[0] for x in modes])
            shr = np.array([max(x[2], x[3]) / x[1] if x[1] > 0 else 0 for x in modes])
            ani = np.array([max(x[2], x[3]) / max(min(x[2], x[3]), 1e-300) for x in modes])
            ax[j].plot(t, shr, color=f"C{i}", lw=1)
            rows += [[eps, i, f"{tt:g}", f"{a1:.4g}", f"{a2:.4g}"]
                     for tt, a1, a2 in zip(t, shr, ani)]
        for sh in SHARES:
            ax[j].axhline(sh, color="k", ls=":", lw=0.8)
        ax[j].axvline(est, color="k", ls="--", label=f"L^2/(64 nu t0) = {est:.0f}")
        ax[j].set(xlabel="tau", ylabel="stronger lowest transverse pair / flow energy",
                  title=f"epsilon = {eps:g}", ylim=(0, 1))
        ax[j].legend()
        for sh in SHARES:
            m_, e_, n_ = mean_err(onsets[sh])
            each = ", ".join("–" if not np.isfinite(x) else f"{x:.0f}" for x in onsets[sh])
            report.append(f"| {eps:g} | {sh:g} | {m_:.0f} ± {e_:.0f} | {n_} of {len(mem)} "
                          f"(to tau = {end:g}) | {each} | {est:.0f} |")
        if j == 0:
            # The flow before and after the transition, one member, on the 3 sigma cells.
            chosen = onsets[SHARES[0]]
            first = next((k for k, x in enumerate(chosen) if np.isfinite(x)), None)
            if first is not None:
                with h5py.File(os.path.join(mem[first], "particles.h5"), "r") as f:
                    taus_f = f["fields/tau"][()]
                    show = []
                    for target in (chosen[first] * 0.5, chosen[first] + 100):
                        k = int(np.argmin(abs(taus_f - target)))
                        n, g = f["fields/n/value"][k], f["fields/g/value"][k]
                        show.append((taus_f[k], n, g))
                # One panel with both flows side by side (left: before, right: after).
                for side, (tk, n, g) in enumerate(show):
                    M = n.shape[0]
                    u = np.where(n[..., None] > 0, g / np.maximum(n, 1e-300)[..., None], 0)
                    x = (np.arange(M) + 0.5) * 126.0 / M + side * 140.0
                    X, Y = np.meshgrid(x, (np.arange(M) + 0.5) * 126.0 / M)
                    s_ = 3
                    ax[2].quiver(X[::s_, ::s_], Y[::s_, ::s_], u[::s_, ::s_, 0], u[::s_, ::s_, 1],
                                 color=f"C{side}", label=f"tau = {tk:.0f}")
                ax[2].set(aspect="equal", title=f"flow before / after (member {first})",
                          xticks=[], yticks=[])
                ax[2].legend(loc="upper center", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "shear_transition.png"), dpi=110)
    plt.close(fig)
    write_csv(os.path.join(out, "shear_transition.csv"),
              ["epsilon", "member", "tau", "lowest_mode_share", "anisotropy"], rows)

    report += ["", "## Linear theory", "",
               f"q_perp* = {theory['q_perp_star']:.6g}, q_H* = {theory['q_H_star']:.6g}, "
               f"q_m = {theory['q_m']:.6g}, transition estimate tau_tr = L^2/(64 nu t0) = "
               f"{theory['tau_tr']:.0f} (dispersion/dispersion.png).", ""]
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(report) + "\n")
    print(os.path.join(out, "report.md"))
    if a.check:
        failures = []
        if not hcs_energy < 0.01:
            failures.append(f"E departs from Haff by {hcs_energy:.3g} before tau = 40")
        if not hcs_clock < 0.01:
            failures.append(f"tau(t) departs from the HCS law by {hcs_clock:.3g}")
        for t, i_, f_, _, _ in fine_checks:
            if not (i_ < 1e-12 and abs(f_) < 0.01):
                failures.append(f"fine G_nn at tau = {t:g}: {i_:.3g} from -1 inside the disks, "
                                f"{f_:.3g} at 20-30 sigma")
        if failures:
            sys.exit("reference_figures: " + "; ".join(failures))


if __name__ == "__main__":
    # The continuum has no frames before its hand-over: means over no member there are NaN.
    warnings.simplefilter("ignore", RuntimeWarning)
    main()
