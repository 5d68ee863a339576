#!/usr/bin/python3
"""Error against cost of `granflow tradeoff` (OUT/tradeoff.csv -> OUT/tradeoff.png).

    /usr/bin/python3 scripts/plot_tradeoff.py OUT_DIR
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(out):
    rows = list(csv.DictReader(open(os.path.join(out, "tradeoff.csv"))))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, label in ((axes[0], "error_E", r"error of $E(\tau)$"),
                           (axes[1], "error_xi", r"error of $\xi(\tau)$")):
        pts = [(float(r["wall_seconds"]), float(r[key]), r["setting"], r["pareto"] == "1")
               for r in rows if r[key] not in ("nan", "") and float(r[key]) > 0]
        for w, e, name, front in pts:
            ax.loglog(w, e, "o", color="tab:red" if front else "tab:blue")
            ax.annotate(name, (w, e), fontsize=6, xytext=(3, 3), textcoords="offset points")
        front = sorted((w, e) for w, e, _, f in pts if f)
        if front:
            ax.loglog(*zip(*front), "-", color="tab:red", lw=1, label="Pareto front (E)")
            ax.legend(fontsize=8)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel(label + " against the reference")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tradeoff.png"), dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
