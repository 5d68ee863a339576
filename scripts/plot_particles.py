#!/usr/bin/python3
"""Plots of a granflow particle run (particles.h5, H5MD layout).

Usage: /usr/bin/python3 scripts/plot_particles.py OUT_DIR_OR_FILE [--out DIR]

Writes, next to the file unless --out says otherwise:
  energy.png      ln E/E0 against tau and tau against t, with the Haff predictions
  sonine.png      a2(tau) against the van Noije-Ernst value
  velocity.png    velocity-component distributions at the recorded tau, against the Gaussian
  fields.png      density maps with coarse-grained flow arrows at the recorded tau
Needs Debian's python3-numpy, python3-matplotlib and python3-h5py (run with /usr/bin/python3).
"""
import argparse
import math
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def henderson_chi(phi):
    return (1 - 7 * phi / 16) / (1 - phi) ** 2


def sonine_a2(d, alpha):
    return 16 * (1 - alpha) * (1 - 2 * alpha**2) / (
        9 + 24 * d - alpha * (41 - 8 * d) + 30 * (1 - alpha) * alpha**2)


def save(fig, path):
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    print(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path")
    ap.add_argument("--out")
    args = ap.parse_args()
    path = args.path
    if os.path.isdir(path):
        path = os.path.join(path, "particles.h5")
    out = args.out or os.path.dirname(os.path.abspath(path))
    os.makedirs(out, exist_ok=True)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        sys.exit(f"plot_particles: {path}: cannot open ({e})")

    par = f["parameters"].attrs
    d, N, L, alpha, phi = int(par["dimension"]), int(par["N"]), float(par["L"]), float(par["alpha"]), float(par["phi"])
    if d != 2:
        print("plot_particles: only the series plots are drawn for d = 3")
    obs = f["observables"]
    tau = obs["tau/value"][:]
    t = obs["tau/time"][:]
    lnE = obs["ln_energy_ratio/value"][:]
    a2 = obs["a2/value"][:]

    gamma0 = (1 - alpha**2) / (2 * d)
    a2_th = sonine_a2(d, alpha)
    rate = 2 * gamma0 * (1 + 3 * a2_th / 16) / (1 - a2_th / 16)
    n = N / L**d
    chi = henderson_chi(phi) if d == 2 else (1 - phi / 2) / (1 - phi) ** 3
    omega0 = (math.sqrt(2 * math.pi) if d == 2 else 2 * math.sqrt(2 * math.pi)) * n * chi * math.sqrt(2.0)
    t_e = 1 / (omega0 * gamma0) if gamma0 > 0 else float("inf")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ax[0].plot(tau, lnE, label="particles")
    ax[0].plot(tau, -rate * tau, "--", label=r"Haff: $-2\gamma_0(1+3a_2/16)/(1-a_2/16)\,\tau$")
    ax[0].set_xlabel(r"$\tau$ (collisions per particle)")
    ax[0].set_ylabel(r"$\ln E/E_0$")
    ax[0].legend()
    ax[0].set_title(f"N={N}, L={L:g}, $\\phi$={phi:.3f}, $\\alpha$={alpha:g}")
    ax[1].plot(t, tau, label="particles")
    if gamma0 > 0:
        tt = np.linspace(0, t.max(), 400)
        ax[1].plot(tt, np.log1p(tt / t_e) / gamma0, "--", label=r"Haff: $\gamma_0\tau=\ln(1+t/t_e)$")
    ax[1].set_xlabel("t")
    ax[1].set_ylabel(r"$\tau$")
    ax[1].legend()
    fig.tight_layout()
    save(fig, os.path.join(out, "energy.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(tau, a2, lw=0.8, label="particles")
    ax.axhline(a2_th, color="k", ls="--", label="van Noije-Ernst")
    ax.set_xlabel(r"$\tau$")
    ax.set_ylabel(r"$a_2$")
    ax.legend()
    fig.tight_layout()
    save(fig, os.path.join(out, "sonine.png"))

    if "velocity_distribution" in obs:
        g = obs["velocity_distribution"]
        R = float(g.attrs["range"])
        pdf = g["component/value"][:]
        htau = g["component/tau"][:]
        c = np.linspace(-R, R, pdf.shape[1] + 1)
        mid = 0.5 * (c[1:] + c[:-1])
        fig, ax = plt.subplots(figsize=(6, 4))
        for k in range(pdf.shape[0]):
            ax.semilogy(mid, np.where(pdf[k] > 0, pdf[k], np.nan), drawstyle="steps-mid", label=f"$\\tau$={htau[k]:g}")
        ax.semilogy(mid, np.exp(-mid**2) / math.sqrt(math.pi), "k--", label="Gaussian")
        ax.set_xlabel(r"$c_x = v_x/v_0$")
        ax.set_ylabel("pdf")
        ax.legend()
        fig.tight_layout()
        save(fig, os.path.join(out, "velocity.png"))

    if "fields" in f and d == 2:
        fl = f["fields"]
        ftau = fl["tau"][:]
        nfield = fl["n/value"][:]
        gfield = fl["g/value"][:]
        M = nfield.shape[1]
        k = len(ftau)
        fig, axes = plt.subplots(1, k, figsize=(4 * k, 4), squeeze=False)
        x = (np.arange(M) + 0.5) * L / M
        step = max(1, M // 32)
        for j in range(k):
            ax = axes[0][j]
            im = ax.imshow(nfield[j] / n, origin="lower", extent=[0, L, 0, L], cmap="viridis")
            u = np.divide(gfield[j, :, :, 0], nfield[j], out=np.zeros_like(nfield[j]), where=nfield[j] > 0)
            v = np.divide(gfield[j, :, :, 1], nfield[j], out=np.zeros_like(nfield[j]), where=nfield[j] > 0)
            ax.quiver(x[::step], x[::step], u[::step, ::step], v[::step, ::step], color="w", scale=None)
            ax.set_title(f"$n/n_0$ and flow, $\\tau$={ftau[j]:g}")
            fig.colorbar(im, ax=ax, fraction=0.046)
        fig.tight_layout()
        save(fig, os.path.join(out, "fields.png"))


if __name__ == "__main__":
    main()
