#!/usr/bin/python3
"""The stability envelope: granflow's continuum and particle engine at the corners of
dissipation, density, resolution, amplitude and run length.

    /usr/bin/python3 scripts/envelope.py [--quick] [--out DIR] [--markdown docs/envelope.md]

Each corner is run as `build/granflow run` with --set overrides of a base scene; the table
says for each whether it reached tau_end (with its mass drift and energy-balance residual, or
the particles' overlap count and TC collisions) or stopped, and with which message. --quick
runs shorter versions (what the tests use). Exit 1 when any corner breaks the contract:
finish with mass and momentum conserved to 1e-12 (continuum) or without overlaps (particles),
or stop with a one-line message naming tau and the cause.
"""
import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.path.join(ROOT, "build", "granflow")

CONTINUUM = """[run]
kind = "continuum"
tau_end = {tau}
[system]
dimension = 2
L = {L}
phi = {phi}
epsilon = {eps}
seed = 1
[continuum]
grid = {grid}
integrator = "imex4"
rtol = 1e-5
tc = {tc}
[continuum.initial]
kind = "noise"
amplitude = {amp}
smoothing = {smooth}
[observables]
series_dtau = {dtau}
"""

# The continuum between walls (channel or closed box; a noise start of relative amplitude).
WALL_CONTINUUM = """[run]
kind = "continuum"
tau_end = {tau}
[system]
dimension = 2
L = {L}
phi = {phi}
epsilon = {eps}
seed = 1
[boundary]
kind = "{walls}"
wall_temperature = {tw}
temperature_jump = {jump}
[continuum]
grid = {grid}
rtol = 1e-5
[continuum.initial]
kind = "noise"
amplitude = {amp}
[observables]
series_dtau = {dtau}
"""

PARTICLES = """[run]
tau_end = {tau}
[system]
dimension = 2
N = {N}
phi = {phi}
epsilon = {eps}
seed = 1
[particles]
equilibration = 2.0
tc = {tc}
{boundary}[observables]
series_dtau = {dtau}
"""


def corners(quick):
    t = 0.1 if quick else 1.0
    c = []
    for eps in (0.001, 0.1, 0.5):
        for phi in (0.01, 0.25, 0.6):
            c.append(("continuum", dict(tau=200 * t, L=200.0, phi=phi, eps=eps, grid=32, amp=1.0,
                                        smooth=8.0, dtau=10 * t)))
            c.append(("particles", dict(tau=200 * t, N=2000, phi=phi, eps=eps, tc=1e-6,
                                        dtau=10 * t)))
    # Resolution, amplitude and length.
    c.append(("continuum", dict(tau=100 * t, L=500.0, phi=0.25, eps=0.1, grid=32, amp=1.0,
                                smooth=8.0, dtau=10 * t)))
    if not quick:
        c.append(("continuum", dict(tau=100.0, L=500.0, phi=0.25, eps=0.1, grid=256, amp=1.0,
                                    smooth=8.0, dtau=10.0)))
    c.append(("continuum", dict(tau=50 * t, L=200.0, phi=0.25, eps=0.1, grid=32, amp=5.0,
                                smooth=0.0, dtau=5 * t)))
    c.append(("continuum", dict(tau=10000 * t, L=100.0, phi=0.25, eps=0.1, grid=32, amp=1.0,
                                smooth=8.0, dtau=100 * t)))
    # The continuum's TC model (continuum.tc, mean free times) past the tc = 0 corner's stop
    # at tau = 190: the same corner to tau = 1000.
    c.append(("continuum", dict(tau=1000 * t, L=200.0, phi=0.25, eps=0.1, grid=32, amp=1.0,
                                smooth=8.0, dtau=10 * t, tc=0.1)))
    c.append(("particles", dict(tau=10000 * t, N=1000, phi=0.05, eps=0.1, tc=1e-6,
                                dtau=100 * t)))
    c.append(("particles", dict(tau=200 * t, N=2000, phi=0.6, eps=0.5, tc=0.0, dtau=10 * t)))
    # The largest grid of the issue (a short run: one RHS costs ~1.3 s at 2048^2).
    if not quick:
        c.append(("continuum", dict(tau=0.5, L=4096.0, phi=0.25, eps=0.1, grid=2048, amp=1.0,
                                    smooth=8.0, dtau=0.25)))
    # Walls: between thermal walls (with the temperature jump) weak to strong dissipation, and
    # a closed specular box strongly inelastic; the particles in the same channel.
    for eps in (0.001, 0.1, 0.5):
        c.append(("walls", dict(tau=500 * t, L=60.0, phi=0.25, eps=eps, grid=16, amp=0.01,
                                walls="channel", tw="1.0", jump="true", dtau=10 * t)))
    c.append(("walls", dict(tau=200 * t, L=100.0, phi=0.25, eps=0.5, grid=16, amp=0.02,
                            walls="box", tw="0.0", jump="false", dtau=10 * t)))
    c.append(("particles", dict(tau=500 * t, N=1146, phi=0.25, eps=0.5, tc=1e-6, dtau=10 * t,
                                boundary='[boundary]\nkind = "channel"\nwall_temperature = 1.0\n')))
    for k, p in c:
        p.setdefault("boundary", "")
        if k == "continuum":
            p.setdefault("tc", 0.0)
    return c


def describe(kind, p):
    if kind == "continuum":
        return "eps=%g phi=%g grid=%d L=%g amp=%g tau_end=%g%s" % (
            p["eps"], p["phi"], p["grid"], p["L"], p["amp"], p["tau"],
            " tc=%g" % p["tc"] if p["tc"] else "")
    if kind == "walls":
        return "%s T_w=%s jump=%s eps=%g phi=%g grid=%d L=%g amp=%g tau_end=%g" % (
            p["walls"], p["tw"], p["jump"], p["eps"], p["phi"], p["grid"], p["L"], p["amp"],
            p["tau"])
    return "eps=%g phi=%g N=%d tc=%g tau_end=%g%s" % (
        p["eps"], p["phi"], p["N"], p["tc"], p["tau"], " channel T_w=1" if p["boundary"] else "")


def run(kind, p, out):
    scene = os.path.join(out, "scene.toml")
    template = {"continuum": CONTINUUM, "walls": WALL_CONTINUUM, "particles": PARTICLES}[kind]
    with open(scene, "w") as f:
        f.write(template.format(**p))
    t0 = time.time()
    r = subprocess.run([EXE, "run", scene, "--out", os.path.join(out, "o"), "--quiet"],
                       capture_output=True, text=True)
    wall = time.time() - t0
    summary = {}
    path = os.path.join(out, "o", "summary.json")
    if os.path.exists(path):
        with open(path) as f:
            summary = json.load(f)
    return r.returncode, r.stderr.strip().splitlines()[-1:] or [""], wall, summary


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "envelope"))
    ap.add_argument("--markdown", default=None)
    ap.add_argument("--select", default=None, help="only corners whose description has this")
    a = ap.parse_args()
    rows = []
    for i, (kind, p) in enumerate(corners(a.quick)):
        if a.select and a.select not in describe(kind, p):
            continue
        out = os.path.join(a.out, "c%02d" % i)
        os.makedirs(out, exist_ok=True)
        code, err, wall, s = run(kind, p, out)
        what = describe(kind, p)
        if kind in ("continuum", "walls"):
            if code == 0:
                outcome = "ran: mass drift %.1e, energy balance %.1e" % (
                    s.get("mass_drift", float("nan")), s.get("energy_balance_residual", float("nan")))
            else:
                outcome = "stopped (exit %d): %s" % (code, err[0].replace("granflow: error: ", "")[:400])
        else:
            if code == 0:
                outcome = "ran: overlaps %s, TC collisions %s, %.3g coll/s" % (
                    s.get("overlaps"), s.get("tc_collisions"), s.get("collisions_per_second", 0))
            else:
                outcome = "stopped (exit %d): %s" % (code, err[0].replace("granflow: error: ", "")[:400])
        # The contract: a run either finishes with its invariants intact or stops with a
        # one-line message saying where and why.
        if code == 0 and kind == "continuum":
            ok = s.get("mass_drift", 1) < 1e-12 and s.get("momentum_drift", 1) < 1e-12
        elif code == 0 and kind == "walls":  # walls exchange momentum; mass is kept
            ok = s.get("mass_drift", 1) < 1e-12
        elif code == 0:
            ok = s.get("overlaps", 1) == 0
        elif code == 1:
            ok = ("stopped at tau" in err[0]) or ("collapse" in err[0])
        else:
            ok = False
        if not ok:
            outcome += "  <-- CONTRACT BROKEN"
        rows.append((kind, what, code if ok else -1, wall, outcome))
        print("%-9s %-55s exit %d %6.1f s  %s" % (kind, what, code, wall, outcome), flush=True)
        if a.select:
            continue
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write("# Stability envelope\n\nMade by `scripts/envelope.py%s` on this machine "
                    "kind; each row is one run.\n\n" % (" --quick" if a.quick else ""))
            f.write("| module | corner | exit | wall s | outcome |\n|---|---|---|---|---|\n")
            for kind, what, code, wall, outcome in rows:
                f.write("| %s | %s | %d | %.1f | %s |\n" % (kind, what, code, wall,
                                                            outcome.replace("|", "/")))
    bad = [r for r in rows if r[2] < 0]
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
