#!/usr/bin/python3
"""Continuum against particles as the box grows (issue: the speed-accuracy trade).

    /usr/bin/python3 scripts/box_sweep.py [--L 100,200,400] [--tau 150] [--cell 4] [--eps 0.1]

Runs one coupled scene per box side L (phi = 0.25, cells of `cell` sigma, hand-over at
tau = 10) and prints, per L, the wall time of each instrument and the continuum's E and xi
against the particles at the last common frame (from compare/frames.csv).
"""
import argparse
import csv
import json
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
tc = 1e-6
[coupling]
tau_0 = 10.0
[continuum]
grid = {grid}
integrator = "imex4"
rtol = 1e-5
[observables]
series_dtau = 5.0
fields_tau = [10.0, {half}, {tau}]
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--L", default="100,200,400")
    ap.add_argument("--tau", type=float, default=150.0)
    ap.add_argument("--cell", type=float, default=4.0)
    ap.add_argument("--eps", type=float, default=0.1)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "box_sweep"))
    a = ap.parse_args()
    print("| L | N | grid | particles s | continuum s | continuum/particles cost | E_c/E_p | xi_c/xi_p |")
    print("|---|---|---|---|---|---|---|---|")
    for L in [float(x) for x in a.L.split(",")]:
        grid = max(8, int(round(L / a.cell / 4)) * 4)
        out = os.path.join(a.out, "L%g" % L)
        os.makedirs(out, exist_ok=True)
        scene = os.path.join(out, "scene.toml")
        with open(scene, "w") as f:
            N = int(round(0.25 * L * L / (3.141592653589793 / 4)))  # phi = 0.25
            f.write(SCENE.format(tau=a.tau, L=L, N=N, eps=a.eps, grid=grid, half=a.tau / 2))
        r = subprocess.run([os.path.join(ROOT, "build", "granflow"), "run", scene, "--out",
                            os.path.join(out, "run"), "--quiet"], capture_output=True, text=True)
        s = json.load(open(os.path.join(out, "run", "summary.json")))
        wp = s["particles"]["wall_seconds"]
        wc = s["continuum"]["wall_seconds"]
        rows = list(csv.DictReader(open(os.path.join(out, "run", "compare", "frames.csv"))))
        last = rows[-1]
        ratio_e = float(last["E_continuum"]) / float(last["E_particles"])
        try:
            ratio_xi = float(last["xi_continuum"]) / float(last["xi_particles"])
        except (ValueError, ZeroDivisionError):
            ratio_xi = float("nan")
        status = "" if r.returncode == 0 else " (continuum stopped at tau = %s)" % s["continuum"].get("tau")
        print("| %g | %d | %d | %.3g | %.3g | %.3g | %.3f | %.3f |%s" % (
            L, N, grid, wp, wc, wc / wp, ratio_e, ratio_xi, status))


if __name__ == "__main__":
    main()
