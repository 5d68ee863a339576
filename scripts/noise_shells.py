#!/usr/bin/python3
"""The particles' S_perp(k, tau) shell by shell against the noisy linear theory with the
equilibrium-like (Landau-Lifshitz) noise and with the particles' measured granular noise.

Takes a particle ensemble (granflow run with run.realisations, fields at tau = 0 and TAU) and
grows each shell of its tau = 0 spectrum by the theory's ratio S(k, TAU)/S_eq (granflow
dispersion --spectra-tau, Garzo-Dufty transport), as docs/reference_figures.md does; prints per
shell the particles' mean and standard error, both theories and their residuals, and the
stable shells' (k > k_perp*) mean of particles over theory with its standard error.

    /usr/bin/python3 scripts/noise_shells.py ENSEMBLE_DIR --phi 0.05 --alpha 0.9 --L 400 --tau 40
"""
import argparse
import csv
import json
import math
import os
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def theory(exe, a, shells, noise, out):
    cmd = [exe, "dispersion", "--dim", "2", "--phi", str(a.phi), "--alpha", str(a.alpha),
           "--L", str(a.L), "--transport", "garzo_dufty", "--spectra-tau", str(a.tau),
           "--shells", str(shells), "--noise", noise, "--no-plot", "--json", "--out", out]
    j = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    return j, j["noisy_spectra"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("ensemble")
    ap.add_argument("--phi", type=float, required=True)
    ap.add_argument("--alpha", type=float, required=True)
    ap.add_argument("--L", type=float, required=True)
    ap.add_argument("--tau", type=float, default=40.0)
    ap.add_argument("--granflow", default=os.path.join(ROOT, "build", "granflow"))
    a = ap.parse_args()
    rows = list(csv.DictReader(open(os.path.join(a.ensemble, "ensemble_particles_spectra.csv"))))
    at = lambda t: [r for r in rows if abs(float(r["tau"]) - t) < 1e-6]
    s0, s1 = at(0.0), at(a.tau)
    shells = len(s1)
    with tempfile.TemporaryDirectory() as tmp:
        j, ll_all = theory(a.granflow, a, shells, "landau_lifshitz", tmp)
        _, gr_all = theory(a.granflow, a, shells, "granular", tmp)
    ll, gr = ll_all["perp"], gr_all["perp"]
    kp = j["q_perp_star"] * math.sqrt(j["gamma0"])
    r = gr_all["stress_noise"]
    print(f"k_perp* = {kp:.4f}/sigma; measured stress noise ratio r = {r}; ll: Landau-Lifshitz, "
          "gr: granular")
    print("   k      S(0)    particles        LL   (res)    granular (res)")
    stable = {"ll": [], "gr": []}
    within = {"ll": 0, "gr": 0}
    for m in range(shells):
        k = float(s1[m]["k"])
        p, e = float(s1[m]["S_perp"]), float(s1[m]["S_perp_err"])
        b, be = float(s0[m]["S_perp"]), float(s0[m]["S_perp_err"])
        t_ll, t_gr = b * ll[m], b * gr[m]
        err = math.hypot(e, be * ll[m])
        print(f"{k:.4f} {b:8.3f} {p:8.3f} ± {e:6.3f} {t_ll:8.3f} ({(p - t_ll) / err:+5.2f}) "
              f"{t_gr:8.3f} ({(p - t_gr) / err:+5.2f})")
        within["ll"] += abs(p - t_ll) < 2 * err
        within["gr"] += abs(p - t_gr) < 2 * err
        if k > 1.3 * kp:
            stable["ll"].append((p / t_ll, err / t_ll))
            stable["gr"].append((p / t_gr, err / t_gr))
    # S_nn over the same stable shells: the granular noise scales the stress only.
    for key, th in (("ll", ll_all["nn"]), ("gr", gr_all["nn"])):
        num = den = 0.0
        for m in range(shells):
            if float(s1[m]["k"]) > 1.3 * kp:
                t = float(s0[m]["S_nn"]) * th[m]
                e = float(s1[m]["S_nn_err"]) / t
                num += float(s1[m]["S_nn"]) / t / e**2
                den += 1 / e**2
        if den:
            print(f"stable shells' S_nn, particles/theory ({key}) = {num / den:.4f} ± "
                  f"{1 / math.sqrt(den):.4f}")
    for key in within:
        print(f"shells within 2 standard errors ({key}): {within[key]} of {shells}")
    for key, v in stable.items():
        if not v:
            continue
        w = [1 / x[1] ** 2 for x in v]
        mean = sum(x[0] * wi for x, wi in zip(v, w)) / sum(w)
        print(f"stable shells (k > 1.3 k_perp*, {len(v)}): particles/theory ({key}) = "
              f"{mean:.4f} ± {1 / math.sqrt(sum(w)):.4f}")


if __name__ == "__main__":
    main()
