#!/usr/bin/python3
"""The same periodic continuum scenes on 1 and on 2 ranks (mpirun), through the program.

    check_mpi_run.py GRANFLOW MPIEXEC OUT

With fixed steps the two runs take the same steps, so their fields, restart states and
summary figures must agree to round-off (1e-12 relative): 2D with erk5, 3D with imex4 (the
distributed implicit solve). A restart frame written on 2 ranks continues on 1 and the reverse
(the one-rank layout of restart frames). A scene the ranks cannot share is refused on one line.
With adaptive steps the error control amplifies round-off (the error estimate is a difference
of nearly equal solutions, so the step sizes differ at ~1e-7 relative), so that run is held to
1e-8 only. The energy balance, a residual already relative to E(0), is compared as it is.
"""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

GRANFLOW, MPIEXEC, OUT = sys.argv[1], sys.argv[2], sys.argv[3]
MPI = [MPIEXEC, "--allow-run-as-root", "--oversubscribe", "-np"]

SCENE_2D = """[run]
kind = "continuum"
tau_end = 12.0
[system]
dimension = 2
L = 200.0
phi = 0.25
epsilon = 0.1
seed = 3
[continuum]
grid = 48
integrator = "erk5"
rtol = 1e-6
fixed_step = 0.05
[continuum.initial]
kind = "noise"
smoothing = 4.0
[observables]
series_dtau = 1.0
fields_tau = [0.0, 6.0, 12.0]
"""

SCENE_3D = """[run]
kind = "continuum"
tau_end = 4.0
[system]
dimension = 3
L = 60.0
phi = 0.2
epsilon = 0.2
seed = 4
[continuum]
grid = 16
integrator = "imex4"
rtol = 1e-6
fixed_step = 0.05
[continuum.initial]
kind = "noise"
smoothing = 4.0
[observables]
series_dtau = 1.0
fields_tau = [0.0, 2.0, 4.0]
"""

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def run(ranks, scene, out, *sets):
    cmd = ([] if ranks == 1 else MPI + [str(ranks)]) + [GRANFLOW, "run", scene, "--out", out,
                                                        "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    return subprocess.run(cmd, capture_output=True, text=True)


def relative(a, b):
    scale = np.max(np.abs(a))
    return np.max(np.abs(a - b)) / scale if scale > 0 else np.max(np.abs(a - b))


def compare(one, two, tol, label, frames=True):
    a = h5py.File(os.path.join(one, "continuum.h5"), "r")
    b = h5py.File(os.path.join(two, "continuum.h5"), "r")
    names = []
    if frames:
        a["fields"].visit(lambda n: names.append("fields/" + n)
                          if n.endswith("value") and isinstance(a["fields/" + n], h5py.Dataset)
                          else None)
        names += ["restart/frame_%d/state" % k for k in range(len(a["fields/tau"]))]
    names += ["observables/ln_energy_ratio/value", "observables/tau_H/value",
              "spectra/perp/value", "spectra/nn/value"]
    worst = 0.0
    for n in names:
        if n not in a:
            continue
        x, y = a[n][:], b[n][:]
        check(x.shape == y.shape, "%s: %s same shape" % (label, n))
        if x.shape == y.shape:
            worst = max(worst, relative(x, y))
    check(worst < tol, "%s: fields, states and series within %.0e (worst %.2e)"
          % (label, tol, worst))
    # The energy balance is a residual already relative to E(0): compared as it is.
    x, y = a["observables/energy_balance/value"][:], b["observables/energy_balance/value"][:]
    err = np.max(np.abs(x - y))
    check(err < tol, "%s: energy balance within %.0e of E(0) (%.2e)" % (label, tol, err))
    sa = json.load(open(os.path.join(one, "summary.json")))
    sb = json.load(open(os.path.join(two, "summary.json")))
    for k in ("tau", "tau_H", "t", "ln_energy_ratio", "energy_balance_residual"):
        d = abs(sa[k] - sb[k]) / (1.0 if k == "energy_balance_residual" else abs(sa[k]))
        check(d < tol, "%s: summary %s %.17g vs %.17g" % (label, k, sa[k], sb[k]))
    check(sa["status"] == sb["status"] == "tau_end reached", label + ": both reached tau_end")
    return sa, sb


def main():
    shutil.rmtree(OUT, ignore_errors=True)
    os.makedirs(OUT)
    s2 = os.path.join(OUT, "s2.toml")
    s3 = os.path.join(OUT, "s3.toml")
    open(s2, "w").write(SCENE_2D)
    open(s3, "w").write(SCENE_3D)
    d = lambda name: os.path.join(OUT, name)

    for scene, tag in ((s2, "2D erk5"), (s3, "3D imex4")):
        r1 = run(1, scene, d(tag[:2] + "_one"))
        r2 = run(2, scene, d(tag[:2] + "_two"))
        check(r1.returncode == 0 and r2.returncode == 0,
              "%s: both runs succeed (%s %s)" % (tag, r1.stderr.strip(), r2.stderr.strip()))
        if r1.returncode or r2.returncode:
            continue
        sa, sb = compare(d(tag[:2] + "_one"), d(tag[:2] + "_two"), 1e-12, tag + ", 1 vs 2 ranks")
        check(sa["steps"] == sb["steps"], "%s: the same steps (%d, %d)"
              % (tag, sa["steps"], sb["steps"]))

    # Measured FFT plans (continuum.fft_measure): other algorithms, the same results to
    # round-off.
    r = run(2, s2, d("2D_measure"), "continuum.fft_measure=true")
    check(r.returncode == 0, "2D with measured plans on 2 ranks runs (%s)" % r.stderr.strip())
    if r.returncode == 0:
        compare(d("2D_one"), d("2D_measure"), 1e-12, "2D erk5, measured plans on 2 ranks")

    # Restart frames across rank counts: frame 1 of the 2-rank run continued on 1 rank, and of
    # the 1-rank run on 2 ranks, against the uninterrupted run's last frame.
    for ranks, src in ((1, "2D_two"), (2, "2D_one")):
        out = d("restart_on_%d" % ranks)
        r = run(ranks, s2, out, 'continuum.initial.kind="restart"',
                'continuum.initial.path="%s"' % os.path.join(d(src), "continuum.h5"),
                "continuum.initial.frame=1")
        check(r.returncode == 0, "restart of %s on %d rank(s) runs (%s)"
              % (src, ranks, r.stderr.strip()))
        if r.returncode == 0:
            a = h5py.File(os.path.join(d(src), "continuum.h5"), "r")["restart/frame_2/state"][:]
            b = h5py.File(os.path.join(out, "continuum.h5"), "r")["restart/frame_1/state"][:]
            err = relative(a, b)
            check(err < 1e-12, "restart of %s on %d rank(s) reaches its frame 2 (%.2e)"
                  % (src, ranks, err))

    # Adaptive steps: the same scene without the fixed step.
    ra = run(1, s2, d("adaptive_one"), "continuum.fixed_step=0")
    rb = run(2, s2, d("adaptive_two"), "continuum.fixed_step=0")
    check(ra.returncode == 0 and rb.returncode == 0, "adaptive runs succeed")
    if ra.returncode == 0 and rb.returncode == 0:
        compare(d("adaptive_one"), d("adaptive_two"), 1e-8, "2D adaptive, 1 vs 2 ranks")

    # The 3D linear theory through the program on 2 ranks: a small shear mode u_z(x) of the
    # box's longest wavelength grows at z_perp(k) of `granflow dispersion` (independent code:
    # the linear theory's M(k)), within 1 %.
    r = run(2, s3, d("shear3d"), "continuum.fixed_step=0", "continuum.rtol=1e-9",
            "continuum.atol=1e-15", 'continuum.initial.kind="mode"', 'continuum.initial.field="uz"',
            "continuum.initial.amplitude=1e-6", "continuum.initial.wavevector=[1, 0, 0]",
            "run.tau_end=6.0", "observables.fields_tau=[0.0, 6.0]")
    check(r.returncode == 0, "3D shear mode on 2 ranks runs (%s)" % r.stderr.strip())
    disp = subprocess.run([GRANFLOW, "dispersion", "--dim", "3", "--phi", "0.2", "--alpha",
                           "0.8",  # epsilon = 1 - alpha = 0.2 in SCENE_3D
                           "--L", "60", "--json", "--no-plot", "--out", d("disp")],
                          capture_output=True, text=True)
    if r.returncode == 0 and disp.returncode == 0:
        j = json.loads(disp.stdout)
        rows = [x.split(",") for x in open(j["csv"]) if x[0].isdigit()]
        q = np.array([float(x[0]) for x in rows])
        z = np.array([float(x[1]) for x in rows])
        theory = np.interp(j["q_m"], q, z) * j["gamma0"]
        f = h5py.File(os.path.join(d("shear3d"), "continuum.h5"), "r")
        spec = 9 * 16 * 16  # complex modes per field on 16^3
        c = [f["restart/frame_%d/state" % k][:] for k in (0, 1)]
        mode = [complex(v[2 * (3 * spec + 1)], v[2 * (3 * spec + 1) + 1]) for v in c]
        th = f["fields/tau_H"][:]
        measured = np.log(abs(mode[1] / mode[0])) / (th[1] - th[0])
        check(abs(measured / theory - 1) < 0.01,
              "3D shear mode on 2 ranks grows at %.6f per tau_H, linear theory %.6f"
              % (measured, theory))
    else:
        check(False, "dispersion ran (%s)" % disp.stderr.strip())

    # What the ranks cannot share is refused on one line, naming the key.
    bad = subprocess.run(MPI + ["2", GRANFLOW, "run", s2, "--out", d("bad"), "--set",
                                'run.kind="particles"', "--set", "system.N=100"],
                         capture_output=True, text=True)
    lines = [x for x in bad.stderr.splitlines() if x.startswith("granflow")]
    check(bad.returncode != 0 and len(lines) == 1 and "run.kind" in lines[0],
          "particles on 2 ranks refused on one line: %r" % (lines,))

    if failures:
        print("%d check(s) failed" % len(failures))
        sys.exit(1)
    print("all checks passed")


if __name__ == "__main__":
    main()
