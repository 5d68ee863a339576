#!/usr/bin/python3
"""Plot of a granflow dispersion CSV: z_mu/gamma0 against q with thresholds and q_m marked.

Usage: /usr/bin/python3 scripts/plot_dispersion.py dispersion.csv  (writes dispersion.png beside it)
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

path = sys.argv[1]
meta = {}
with open(path) as fh:
    for line in fh:
        if line.startswith("#"):
            for tok in line[1:].split():
                if "=" in tok:
                    k, v = tok.split("=", 1)
                    meta[k] = v
data = np.genfromtxt(path, delimiter=",", skip_header=2, names=True)
fig, ax = plt.subplots(figsize=(7, 4.5))
ax.plot(data["q"], data["z_perp_over_gamma0"], label=r"shear $z_\perp$")
ax.plot(data["q"], data["z_heat_over_gamma0"], label=r"heat $z_H$")
ax.plot(data["q"], data["re_z_sound_over_gamma0"], label=r"sound Re $z_\pm$")
ax.axhline(0, color="k", lw=0.6)
for key, style, label in [("q_perp_star", "--", r"$q_\perp^*$"), ("q_H_star", ":", r"$q_H^*$"), ("q_m", "-.", r"$q_m$")]:
    try:
        x = float(meta[key])
    except (KeyError, ValueError):
        continue
    if np.isfinite(x):
        ax.axvline(x, ls=style, color="gray")
        ax.text(x, ax.get_ylim()[1] * 0.9, label, ha="center")
ax.set_xlabel(r"$q = k\sigma/\sqrt{\gamma_0}$")
ax.set_ylabel(r"$z_\mu/\gamma_0$")
ax.set_ylim(max(ax.get_ylim()[0], -6), 1.3)
ax.set_title(f"d={meta.get('d')}, $\\phi$={meta.get('phi')}, $\\alpha$={meta.get('alpha')} ({meta.get('transport')})")
ax.legend()
fig.tight_layout()
out = os.path.splitext(path)[0] + ".png"
tmp = out + ".tmp.png"
fig.savefig(tmp, dpi=110)
os.replace(tmp, out)
print(out)
