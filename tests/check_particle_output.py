#!/usr/bin/python3
"""Reads a particle run's output back with h5py and checks the declared H5MD layout.

Usage: check_particle_output.py GRANFLOW_EXE SCENE OUT_DIR
Runs the scene briefly (tau_end = 3) and checks every dataset the layout in ARCHITECTURE.md
promises, with shapes and consistency between them. Exit 0 on success, 1 with a message.
"""
import json
import os
import subprocess
import sys

import h5py
import numpy as np

exe, scene, out = sys.argv[1:4]
sets = ["run.tau_end=3.0", "system.N=500", "system.L=40.0", "observables.series_dtau=0.5",
        "observables.histogram_tau=[0.0,3.0]", "observables.fields_tau=[1.0,3.0]",
        "observables.fields_grid=8", "observables.snapshot_tau=[3.0]", "particles.equilibration=2.0"]
cmd = [exe, "run", scene, "--out", out, "--quiet"]
for s in sets:
    cmd += ["--set", s]
subprocess.run(cmd, check=True)

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


with open(os.path.join(out, "summary.json")) as fh:
    summary = json.load(fh)
for key in ["tau", "t", "collisions", "energy_ratio", "tc_collisions", "overlaps", "wall_seconds",
            "collisions_per_second"]:
    check(key in summary, f"summary.json lacks {key}")

f = h5py.File(os.path.join(out, "particles.h5"), "r")
check(list(f["h5md"].attrs["version"]) == [1, 1], "h5md/version is not [1, 1]")
check(f["h5md/creator"].attrs["name"] == b"granflow" or f["h5md/creator"].attrs["name"] == "granflow",
      "h5md/creator name")
check("name" in f["h5md/author"].attrs, "h5md/author has no name")
box = f["particles/all/box"]
check(int(box.attrs["dimension"]) == 2, "box dimension")
check([b.decode() if isinstance(b, bytes) else b for b in box.attrs["boundary"]] == ["periodic", "periodic"],
      "box boundary")
# A time-dependent element beside the snapshots, the edge vectors as the rows of a matrix.
edges = box["edges"]
check(edges["value"].shape == (1, 2, 2) and np.allclose(edges["value"][0], np.diag([40.0, 40.0])),
      "box edges")
check(np.array_equal(edges["step"][()], f["particles/all/position/step"][()]) and
      np.array_equal(edges["time"][()], f["particles/all/position/time"][()]),
      "box edges do not share the snapshots' step and time")
check(os.path.exists(os.path.join(out, "particles.xdmf")), "no particles.xdmf beside the snapshots")

for name in ["position", "velocity"]:
    g = f["particles/all/" + name]
    check(g["value"].shape == (1, 500, 2), f"{name} value shape {g['value'].shape}")
    check(g["step"].shape == (1,) and g["time"].shape == (1,), f"{name} step/time")
st = f["observables/snapshot_tau"]
check(st["value"].shape == st["step"].shape == st["time"].shape == (1,), "snapshot_tau is not an H5MD time series")
check(abs(st["value"][0] - 3.0) < 1e-9, "snapshot tau")
pos = f["particles/all/position/value"][0]
check(np.all((pos >= 0) & (pos < 40.0)), "positions outside the box")

series = ["tau", "energy_ratio", "ln_energy_ratio", "momentum", "a2", "tc_collisions", "collisions"]
n_frames = f["observables/tau/value"].shape[0]
check(n_frames == 7, f"expected 7 series frames (tau = 0, 0.5, ..., 3), got {n_frames}")
for s in series:
    g = f["observables/" + s]
    check(g["value"].shape[0] == n_frames and g["step"].shape == (n_frames,) and
          g["time"].shape == (n_frames,), f"observables/{s} shapes")
tau = f["observables/tau/value"][:]
check(np.allclose(tau, np.arange(7) * 0.5), f"series tau {tau}")
check(np.allclose(np.log(f["observables/energy_ratio/value"][:]), f["observables/ln_energy_ratio/value"][:]),
      "energy_ratio and ln_energy_ratio disagree")
check(np.allclose(2 * f["observables/collisions/value"][:] / 500, tau), "tau != 2C/N")
check(np.all(np.diff(f["observables/tau/time"][:]) > 0), "time not increasing")

fl = f["fields"]
check(fl["n/value"].shape == (2, 8, 8) and fl["g/value"].shape == (2, 8, 8, 2), "field shapes")
check(np.allclose(fl["tau"][:], [1.0, 3.0]), "field tau")
cell = (40.0 / 8) ** 2
check(np.allclose(fl["n/value"][:].sum(axis=(1, 2)) * cell, 500), "fields do not hold N particles")
vd = f["observables/velocity_distribution"]
check(vd["component/value"].shape[0] == 2 and vd["speed/value"].shape == vd["component/value"].shape,
      "velocity distribution shapes")
with open(scene) as fh:
    check(f["parameters/scene"][()].decode() == fh.read(), "stored scene text differs from the file")
check(b"tau_end = 3.0" in f["parameters/scene_effective"][()], "effective scene lacks the --set value")

if failures:
    print("\n".join("FAIL: " + x for x in failures))
    sys.exit(1)
print("layout ok")
