#!/usr/bin/python3
"""The particles' HCS noise over restitution, area fraction and box size (granflow noise).

Runs `granflow noise --json` for every restitution and k/k_perp* asked for (or, with --reuse,
takes the JSON an earlier run left in OUT) and writes OUT/noise.csv and OUT/noise.md: per point
the transverse noise ratio r = D/D_LL with its standard error, the measured S_perp against the
Landau-Lifshitz theory's, the longitudinal spectra over the elastic gas's against the noisy
linear theory's, the longitudinal noise fit and the viscosity from the mode's decay.

    /usr/bin/python3 scripts/noise_sweep.py --alpha 0.9,0.8 --phi 0.05,0.245,0.4 --out out/noise
"""
import argparse
import csv
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--alpha", default="0.9,0.8", help="restitution coefficients")
    ap.add_argument("--phi", default="0.05,0.245,0.4", help="area fractions")
    ap.add_argument("--k-over-kperp", default="1.6", help="boxes, as 2 pi/L over k_perp*")
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--length", type=float, default=40000.0,
                    help="collisions per particle per run (times 0.1/(1 - alpha) above 0.9)")
    ap.add_argument("--granflow", default=os.path.join(ROOT, "build", "granflow"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "noise"))
    ap.add_argument("--reuse", action="store_true", help="take the JSON files already in OUT")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    # Points already measured (any r_*.json in OUT, with --reuse), then the missing ones, one
    # process per point: a point whose stable box would hold too few disks is reported and
    # skipped.
    have = {}
    if a.reuse:
        for name in sorted(os.listdir(a.out)):
            if name.startswith("r_") and name.endswith(".json"):
                try:
                    with open(os.path.join(a.out, name)) as f:
                        for p in json.load(f)["points"]:
                            key = (p["alpha"], p["phi"], round(p["k_over_kperp"], 1))
                            have[key] = p
                except (ValueError, KeyError):
                    pass  # empty or partial: measured again
    rows = []
    for kk in a.k_over_kperp.split(","):
        for alpha in a.alpha.split(","):
            for phi in a.phi.split(","):
                key = (float(alpha), float(phi), round(float(kk), 1))
                if key in have:
                    rows.append(have[key])
                    continue
                # Weaker dissipation relaxes more slowly: longer runs for the same samples.
                length = a.length * max(1.0, 0.1 / (1.0 - float(alpha)))
                path = os.path.join(a.out, f"r_{alpha}_{phi}_{kk}.json")
                cmd = [a.granflow, "noise", "--alpha", alpha, "--phi", phi, "--runs",
                       str(a.runs), "--length", str(length), "--k-over-kperp", kk, "--json"]
                print(" ".join(cmd), file=sys.stderr)
                with open(path + ".part", "w") as f:
                    r = subprocess.run(cmd, stdout=f, stderr=subprocess.PIPE, text=True)
                if r.returncode != 0:
                    print(f"alpha {alpha}, phi {phi}, k/k_perp* {kk}: skipped: "
                          f"{r.stderr.strip()}", file=sys.stderr)
                    os.remove(path + ".part")
                    continue
                os.replace(path + ".part", path)
                with open(path) as f:
                    rows += json.load(f)["points"]
    rows.sort(key=lambda p: (-p["alpha"], p["phi"], p["k_over_kperp"]))
    keys = ["alpha", "phi", "n", "k_sigma", "k_over_kperp", "ratio", "ratio_standard_error",
            "s_perp", "s_perp_standard_error", "s_perp_theory", "s_nn_over_elastic",
            "s_nn_over_elastic_standard_error", "s_nn_theory", "s_par_over_elastic",
            "s_par_theory", "s_tt_over_elastic", "s_tt_theory", "fit_stress_noise",
            "fit_heat_noise", "fit_chi2", "intercept", "intercept_elastic", "nu",
            "nu_standard_error", "nu_elastic", "nu_garzo_dufty", "zeta", "zeta_theory"]
    with open(os.path.join(a.out, "noise.csv.part"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for p in rows:
            w.writerow([p[k] for k in keys])
    os.replace(os.path.join(a.out, "noise.csv.part"), os.path.join(a.out, "noise.csv"))
    md = ["| α | φ | N | kσ | k/k⊥* | r = D/D_LL | S_⊥ (LL theory) | S_nn/S_nn,el (theory) | "
          "S_∥/S_∥,el (theory) | S_θθ/S_θθ,el (theory) | ν (Garzó–Dufty) |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in rows:
        md.append(
            f"| {p['alpha']:g} | {p['phi']:g} | {p['n']} | {p['k_sigma']:.2f} | "
            f"{p['k_over_kperp']:.2f} | {p['ratio']:.3f} ± {p['ratio_standard_error']:.3f} | "
            f"{p['s_perp']:.3f} ({p['s_perp_theory']:.3f}) | "
            f"{p['s_nn_over_elastic']:.3f} ({p['s_nn_theory']:.3f}) | "
            f"{p['s_par_over_elastic']:.3f} ({p['s_par_theory']:.3f}) | "
            f"{p['s_tt_over_elastic']:.3f} ({p['s_tt_theory']:.3f}) | "
            f"{p['nu']:.3f} ({p['nu_garzo_dufty']:.3f}) |")
    with open(os.path.join(a.out, "noise.md.part"), "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(a.out, "noise.md.part"), os.path.join(a.out, "noise.md"))
    print("\n".join(md))


if __name__ == "__main__":
    main()
