#!/usr/bin/python3
"""Continuum against particles as the box grows (issue: the speed-accuracy trade).

    /usr/bin/python3 scripts/box_sweep.py [--L 100,200,400] [--tau 150] [--cells 4,8] [--eps 0.1] [--tc 0]

Runs one coupled scene per box side L and continuum cell size (phi = 0.25, hand-over at
tau = 10) and prints the wall time of each instrument (whole phases, as the coupled run's
summary gives them), the largest relative difference of the continuum's E from the particles'
over the continuum's run, at equal collision count tau and at equal real time t (from
compare/energy.csv), and xi_c/xi_p at the last common frame where both have one.
"""
import argparse
import csv
import json
import math
import os
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = """[run]
kind = "coupled"
tau_end = {tau}
[system]
dimension = 2
N = {N}
L = {L}
epsilon = {eps}
seed = 1
[particles]
equilibration = 5.0
tc = {ptc}
tc_relative = {rel}
[coupling]
tau_0 = 10.0
[continuum]
grid = {grid}
integrator = "imex4"
rtol = 1e-5
tc = {ctc}
[observables]
series_dtau = 5.0
fields_tau = [10.0, {half}, {tau}]
"""


def series(path):
    """ln E/E0 against tau and t per source, from compare/energy.csv."""
    out = {}
    with open(path) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    for r in rows[1:]:
        out.setdefault(r[0], []).append((float(r[1]), float(r[2]), float(r[3])))
    return out


def interp(x, xs, ys):
    for i in range(1, len(xs)):
        if xs[i] >= x:
            w = (x - xs[i - 1]) / (xs[i] - xs[i - 1]) if xs[i] > xs[i - 1] else 1.0
            return ys[i - 1] + w * (ys[i] - ys[i - 1])
    return ys[-1]


def energy_errors(path, tau0, tol=0.05):
    """Over the continuum's series from the hand-over on, at equal collision count tau and at
    equal real time t: the largest |E_c/E_p - 1|, and the tau from which it exceeds tol."""
    e = series(path)
    p, c = e["particles"], [r for r in e["continuum"] if r[0] >= tau0]
    ptau, pt, plne = [r[0] for r in p], [r[1] for r in p], [r[2] for r in p]
    worst = {"tau": 0.0, "t": 0.0}
    parts = {"tau": None, "t": None}
    for tau, t, lne in c:
        for key, x, xs in (("tau", tau, ptau), ("t", t, pt)):
            if x > xs[-1]:
                continue
            err = abs(math.exp(lne - interp(x, xs, plne)) - 1)
            worst[key] = max(worst[key], err)
            if err > tol and parts[key] is None:
                parts[key] = tau
    return worst, parts, c[-1][0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--L", default="100,200,400")
    ap.add_argument("--tau", type=float, default=150.0)
    ap.add_argument("--cells", default="4", help="continuum cell sizes in sigma, one run each")
    ap.add_argument("--eps", type=float, default=0.1)
    ap.add_argument("--tc", type=float, default=0.0,
                    help="the TC model in both, in mean free times (0: particles 1e-6 real, "
                         "continuum none)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "box_sweep"))
    a = ap.parse_args()
    print("| L | N | grid | particles s | continuum s | continuum/particles cost | "
          "max /E_c/E_p - 1/ at equal tau | at equal t | E parts by 5 %% from tau (equal tau, "
          "equal t) | xi_c/xi_p (last common frame) | continuum reached tau |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for L in [float(x) for x in a.L.split(",")]:
        for cell in [float(x) for x in a.cells.split(",")]:
            run_one(a, L, cell)


def run_one(a, L, cell):
    grid = max(8, int(round(L / cell / 4)) * 4)
    out = os.path.join(a.out, "L%g_cell%g" % (L, cell))
    os.makedirs(out, exist_ok=True)
    scene = os.path.join(out, "scene.toml")
    N = int(round(0.25 * L * L / (math.pi / 4)))  # phi = 0.25
    with open(scene, "w") as f:
        f.write(SCENE.format(tau=a.tau, L=L, N=N, eps=a.eps, grid=grid, half=a.tau / 2,
                             ptc=a.tc if a.tc else 1e-6, rel="true" if a.tc else "false",
                             ctc=a.tc))
    r = subprocess.run([os.path.join(ROOT, "build", "granflow"), "run", scene, "--out",
                        os.path.join(out, "run"), "--quiet"], capture_output=True, text=True)
    s = json.load(open(os.path.join(out, "run", "summary.json")))
    wp = s["particles"]["wall_seconds"]
    wc = s["continuum"]["wall_seconds"]
    worst, parts, reached = energy_errors(os.path.join(out, "run", "compare", "energy.csv"), 10.0)
    ratio_xi = float("nan")
    for row in csv.DictReader(open(os.path.join(out, "run", "compare", "frames.csv"))):
        try:
            x = float(row["xi_continuum"]) / float(row["xi_particles"])
        except (ValueError, ZeroDivisionError):
            continue
        if math.isfinite(x):
            ratio_xi = x
    status = "" if r.returncode == 0 else " (stopped)"
    fmt = lambda x: "never" if x is None else "%.0f" % x
    print("| %g | %d | %d | %.3g | %.3g | %.3g | %.3f | %.3f | %s, %s | %.3f | %.0f%s |" % (
        L, N, grid, wp, wc, wc / wp, worst["tau"], worst["t"], fmt(parts["tau"]),
        fmt(parts["t"]), ratio_xi, reached, status), flush=True)


if __name__ == "__main__":
    main()
