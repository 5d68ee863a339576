#!/usr/bin/python3
"""Particles against the continuum in the clustered state, from coupled runs' outputs.

    /usr/bin/python3 scripts/clustered_state.py RUN_DIR [RUN_DIR ...] [--times 2000,8000,...]
                                                [--label NAME] [--markdown FILE]

Each RUN_DIR is the --out of a coupled run that was compared (RUN_DIR/compare/energy.csv and
frames.csv, RUN_DIR/particles/particles.h5, RUN_DIR/continuum/continuum.h5). At equal real
time t (the continuum's E and xi interpolated in ln t to the particles' times): E_c/E_p and
xi_c/xi_p, with the mean and standard error over the runs given (an ensemble of seeds). At
the frames (equal collision count tau): the dense-mass fraction (mass at phi > 0.5 on the
grid cells) of each. Prints a markdown table; --markdown also writes it to FILE.
"""
import argparse
import csv
import math
import os
import sys

import h5py
import numpy as np


def read_energy(path):
    """source -> (tau, t, ln E/E0) arrays from compare/energy.csv."""
    rows = {}
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#")]
    for r in csv.DictReader(lines):
        rows.setdefault(r["source"], []).append(
            (float(r["tau"]), float(r["t"]), float(r["ln_energy_ratio"])))
    return {k: np.array(v) for k, v in rows.items()}


def read_frames(path):
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def interp_log_t(t_from, y_from, t_to):
    """y at t_to, linear in ln t; nan outside the range."""
    ok = (t_from > 0) & np.isfinite(y_from)
    if not ok.any():  # e.g. no vortex minimum in any frame: xi undefined throughout
        return np.full(np.shape(t_to), np.nan)
    lt, y = np.log(t_from[ok]), y_from[ok]
    out = np.interp(np.log(t_to), lt, y, left=np.nan, right=np.nan)
    return out


def dense_fraction(n, phi0, threshold=0.5):
    n = np.asarray(n, dtype=float)
    phi = phi0 * n / n.mean()
    return float(n[phi > threshold].sum() / n.sum())


def one_run(run, times):
    e = read_energy(os.path.join(run, "compare", "energy.csv"))
    p, c = e["particles"], e["continuum"]
    frames = read_frames(os.path.join(run, "compare", "frames.csv"))
    out = {"E": [], "xi": [], "tau_p": []}
    for t in times:
        lnEp = interp_log_t(p[:, 1], p[:, 2], np.array([t]))[0]
        lnEc = interp_log_t(c[:, 1], c[:, 2], np.array([t]))[0]
        out["E"].append(math.exp(lnEc - lnEp) if np.isfinite(lnEc - lnEp) else math.nan)
        out["tau_p"].append(float(np.interp(t, p[:, 1], p[:, 0])))
    # xi at the frames' tau, each instrument's frame at its own t; the continuum's xi(t)
    # interpolated to the particles' frame times, then to the requested times.
    tau_f = np.array([f["tau"] for f in frames])
    t_p = np.interp(tau_f, p[:, 0], p[:, 1])
    t_c = np.interp(tau_f, c[:, 0], c[:, 1])
    xi_p = np.array([f["xi_particles"] for f in frames])
    xi_c = np.array([f["xi_continuum"] for f in frames])
    for t in times:
        xp = interp_log_t(t_p, xi_p, np.array([t]))[0]
        xc = interp_log_t(t_c, xi_c, np.array([t]))[0]
        out["xi"].append(xc / xp if np.isfinite(xc / xp) else math.nan)
    # dense-mass fractions at the frames
    with h5py.File(os.path.join(run, "particles", "particles.h5"), "r") as f:
        out["phi0"] = float(f["parameters"].attrs["phi"])
        np_frames = f["fields/n/value"][:]
        np_tau = f["fields/tau"][:]
    with h5py.File(os.path.join(run, "continuum", "continuum.h5"), "r") as f:
        nc_frames = f["fields/n/value"][:]
        nc_tau = f["fields/tau"][:]
    out["frames"] = (np_tau, np_frames, nc_tau, nc_frames)
    return out


def mean_err(values):
    v = np.array([x for x in values if np.isfinite(x)])
    if len(v) == 0:
        return "–"
    if len(v) == 1:
        return f"{v[0]:.3f}"
    return f"{v.mean():.3f} ± {v.std(ddof=1) / math.sqrt(len(v)):.3f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--times", default="1000,2000,4000,8000,16000,32000,63000")
    ap.add_argument("--label", default="")
    ap.add_argument("--markdown")
    a = ap.parse_args()
    times = [float(x) for x in a.times.split(",")]
    res = [one_run(r, times) for r in a.runs]
    lines = []
    title = a.label or ", ".join(os.path.basename(r.rstrip("/")) for r in a.runs)
    lines.append(f"{title} ({len(res)} run{'s' if len(res) > 1 else ''}):\n")
    lines.append("| t | tau (particles) | E_c/E_p at equal t | xi_c/xi_p at equal t |")
    lines.append("|---|---|---|---|")
    for i, t in enumerate(times):
        lines.append(f"| {t:g} | {np.mean([r['tau_p'][i] for r in res]):.0f} | "
                     f"{mean_err([r['E'][i] for r in res])} | "
                     f"{mean_err([r['xi'][i] for r in res])} |")
    lines.append("")
    lines.append("| tau | dense-mass fraction particles | continuum |")
    lines.append("|---|---|---|")
    tp, _, tc, _ = res[0]["frames"]
    for k, tau in enumerate(tp):
        dp = [dense_fraction(r["frames"][1][k], r["phi0"]) for r in res]
        dc = []
        for r in res:
            ctau = r["frames"][2]
            j = np.where(np.abs(ctau - tau) < 1e-6)[0]
            if len(j):
                dc.append(dense_fraction(r["frames"][3][j[0]], r["phi0"]))
        lines.append(f"| {tau:g} | {mean_err(dp)} | {mean_err(dc)} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.markdown:
        with open(a.markdown, "a") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    sys.exit(main())
