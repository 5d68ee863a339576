#!/usr/bin/python3
"""scripts/cluster_order.py on real particle outputs: its analytic self-test, then two elastic
disk states run by granflow (N = 2500): the liquid at phi = 0.5 must be disordered (mean |psi6|
below 0.7; 0.59 here) and the solid at phi = 0.8, far above the melting of hard disks at
0.72 (Bernard & Krauth 2011), ordered (above 0.9; 0.95 here).

    check_cluster_order.py --granflow BIN --out DIR
"""
import argparse
import math
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "scripts"))
import cluster_order  # noqa: E402


def run_state(granflow, out, phi):
    N = 2500
    L = math.sqrt(N * math.pi / 4 / phi)
    scene = os.path.join(out, f"phi{phi}.toml")
    with open(scene, "w") as f:
        f.write(f"""[run]
kind = "particles"
tau_end = 20.0
[system]
dimension = 2
N = {N}
L = {L!r}
epsilon = 0.0
seed = 5
[particles]
equilibration = 100.0
[observables]
series_dtau = 10.0
snapshot_tau = [20.0]
""")
    run_dir = os.path.join(out, f"phi{phi}")
    subprocess.run([granflow, "run", scene, "--out", run_dir, "--quiet"], check=True)
    [(tau, r, L)] = cluster_order.read_snapshots(os.path.join(run_dir, "particles.h5"))
    order, nb = cluster_order.psi6(r, L, 1.4)
    return order.mean(), nb.mean()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--granflow", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    cluster_order.self_test()
    liquid, nb_l = run_state(a.granflow, a.out, 0.5)
    solid, nb_s = run_state(a.granflow, a.out, 0.8)
    print(f"mean |psi6|: liquid phi = 0.5 {liquid:.3f} ({nb_l:.2f} neighbours), "
          f"solid phi = 0.8 {solid:.3f} ({nb_s:.2f} neighbours)")
    if not liquid < 0.7:
        sys.exit(f"the phi = 0.5 liquid reads as ordered: mean |psi6| = {liquid:.3f} >= 0.7")
    if not solid > 0.9:
        sys.exit(f"the phi = 0.8 solid reads as disordered: mean |psi6| = {solid:.3f} <= 0.9")


if __name__ == "__main__":
    main()
