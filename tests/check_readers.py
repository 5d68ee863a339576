#!/usr/bin/python3
"""Reads granflow's outputs with the readers users have and compares them with h5py's values.

Usage: check_readers.py GRANFLOW_EXE SOURCE_DIR OUT_DIR [--paraview]

Runs four short scenes (periodic continuum in 2D and 3D, a continuum between thermal walls,
particles in 2D and 3D with snapshots), then:
  default     meshio's XDMF TimeSeriesReader on every .xdmf (points, cells, times, every
              attribute) and MDAnalysis' H5MD reader on the 3D particles.h5 (positions,
              velocities, box, times);
  --paraview  the same XDMF files through ParaView's default reader for .xdmf (pvbatch);
              exits 77 (skipped) with a message when pvbatch is not installed.
Every value must equal h5py's to round-off. Exit 0 on success, 1 with the failures listed.
"""
import os
import shutil
import subprocess
import sys
import warnings

import h5py
import numpy as np

exe, source, out = sys.argv[1:4]
paraview = "--paraview" in sys.argv[4:]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def run(scene, name, sets):
    d = os.path.join(out, name)
    cmd = [exe, "run", os.path.join(source, scene), "--out", d, "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True)
    return d


if paraview and shutil.which("pvbatch") is None:
    print("pvbatch not found (ParaView is not installed): ParaView check skipped")
    sys.exit(77)

os.makedirs(out, exist_ok=True)
short = ["run.tau_end=4.0", "observables.fields_tau=[0.0,2.0,4.0]"]
runs = {
    "continuum2d": run("cases/continuum/small.toml", "continuum2d",
                       short + ["continuum.grid=16", "system.L=60.0"]),
    "continuum3d": run("cases/continuum/small.toml", "continuum3d",
                       short + ["system.dimension=3", "continuum.grid=8", "system.L=40.0"]),
    "walls": run("cases/walls/thermal_channel_continuum.toml", "walls", short),
}
for d in (2, 3):
    runs[f"particles{d}d"] = run(
        "cases/default.toml", f"particles{d}d",
        ["run.tau_end=4.0", f"system.dimension={d}", "system.N=400",
         f"system.L={40.0 if d == 2 else 12.0}", "particles.equilibration=0.0",
         "observables.snapshot_tau=[0.0,2.0,4.0]", "observables.fields_tau=[]", "observables.fields_grid=8",
         "observables.histogram_tau=[]"])


def expected(name):
    """What every reader must show for one output: times, points of the first frame, cells'
    node count, and the attributes of each frame, all from h5py."""
    d = runs[name]
    if name.startswith("particles"):
        f = h5py.File(os.path.join(d, "particles.h5"), "r")
        pos = f["particles/all/position/value"][()]
        vel = f["particles/all/velocity/value"][()]
        dim = pos.shape[2]
        pad = lambda a: np.concatenate([a, np.zeros(a.shape[:-1] + (3 - dim,))], axis=-1)
        frames = [{"position": pad(pos[k]), "velocity": pad(vel[k])} for k in range(len(pos))]
        return (os.path.join(d, "particles.xdmf"), f["observables/snapshot_tau/value"][()],
                pos[0], 1, frames)
    f = h5py.File(os.path.join(d, "continuum.h5"), "r")
    fl = f["fields"]
    names = [k for k in ("n", "theta", "T", "vorticity", "ux", "uy", "uz") if k in fl]
    comps = [k for k in ("ux", "uy", "uz") if k in fl]
    shape = fl["n/value"].shape[1:]
    if name == "walls":
        axes = [f["grid/x"][()], f["grid/y"][()]]
    else:
        L = float(fl.attrs["L"])
        axes = [np.arange(s) * L / s for s in shape[::-1]]
    mesh = np.meshgrid(*axes[::-1], indexing="ij")[::-1]  # value[z][y][x] order, x first
    points = np.stack([m.ravel() for m in mesh], axis=1)
    frames = []
    for k in range(fl["n/value"].shape[0]):
        a = {n: fl[n + "/value"][k].ravel() for n in names}
        u = np.zeros((points.shape[0], 3))
        for c, n in enumerate(comps):
            u[:, c] = a[n]
        a["u"] = u
        frames.append(a)
    return os.path.join(d, "continuum.xdmf"), fl["tau"][()], points, 2 ** len(shape), frames


def compare(reader, name, times, points, nodes, frames, got_times, got_points, got_nodes, got):
    check(np.allclose(got_times, times, rtol=1e-14, atol=0), f"{reader} {name}: times")
    check(got_points.shape[0] == points.shape[0] and
          np.allclose(got_points[:, :points.shape[1]], points, rtol=1e-14, atol=1e-12),
          f"{reader} {name}: points")
    check(got_nodes == nodes, f"{reader} {name}: {got_nodes} nodes per cell, not {nodes}")
    check(len(got) == len(frames), f"{reader} {name}: {len(got)} frames, not {len(frames)}")
    for k, (want, have) in enumerate(zip(frames, got)):
        check(sorted(have) == sorted(want),
              f"{reader} {name} frame {k}: attributes {sorted(have)}, not {sorted(want)}")
        for a in want:
            if a in have:
                check(np.array_equal(np.asarray(have[a]).reshape(want[a].shape), want[a]),
                      f"{reader} {name} frame {k}: {a} differs from h5py's")


if not paraview:
    import meshio

    for name in runs:
        xdmf, times, points, nodes, frames = expected(name)
        with meshio.xdmf.TimeSeriesReader(xdmf) as r:
            p, cells = r.read_points_cells()
            got, got_times = [], []
            for k in range(r.num_steps):
                t, pd, _ = r.read_data(k)
                got_times.append(t)
                got.append(pd)
        compare("meshio", name, times, points, nodes, frames, got_times, p,
                cells[0].data.shape[1], got)

    warnings.filterwarnings("ignore")
    import MDAnalysis as mda
    from MDAnalysis.coordinates.H5MD import H5MDReader

    path = os.path.join(runs["particles3d"], "particles.h5")
    f = h5py.File(path, "r")
    pos, vel = f["particles/all/position/value"][()], f["particles/all/velocity/value"][()]
    L = float(f["parameters"].attrs["L"])
    r = H5MDReader(path, convert_units=False)
    check(r.n_atoms == pos.shape[1] and r.n_frames == pos.shape[0], "MDAnalysis: atoms, frames")
    for ts in r:
        k = ts.frame
        # MDAnalysis keeps positions and velocities in single precision.
        check(np.allclose(ts.positions, pos[k], rtol=1e-6, atol=1e-5), f"MDAnalysis: positions {k}")
        check(np.allclose(ts.velocities, vel[k], rtol=1e-6, atol=1e-6), f"MDAnalysis: velocities {k}")
        check(np.allclose(ts.dimensions, [L, L, L, 90, 90, 90], rtol=1e-6), f"MDAnalysis: box {k}")
        check(abs(ts.time - f["particles/all/position/time"][k]) < 1e-9, f"MDAnalysis: time {k}")
    u = mda.Universe.empty(pos.shape[1], trajectory=False)
    u.load_new(path, format="H5MD", convert_units=False)
    check(len(u.trajectory) == pos.shape[0], "MDAnalysis Universe: frames")
else:
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "paraview_dump.py")
    for name in runs:
        xdmf, times, points, nodes, frames = expected(name)
        dump = os.path.join(out, name + "_paraview.npz")
        p = subprocess.run(["pvbatch", script, os.path.abspath(xdmf), dump],
                           capture_output=True, text=True)
        if p.returncode != 0:
            failures.append(f"ParaView {name}: pvbatch failed: {p.stderr.strip()[-400:]}")
            continue
        z = np.load(dump, allow_pickle=False)
        check(str(z["reader"]) == "Xdmf3ReaderS", f"ParaView {name}: reader {z['reader']}")
        got = []
        for k in range(len(z["times"])):
            got.append({key.split("/", 1)[1]: z[key] for key in z.files
                        if key.startswith(f"{k}/")})
        compare("ParaView", name, times, points, nodes, frames, z["times"], z["points"],
                int(z["nodes"]), got)

if failures:
    print("\n".join(failures))
    sys.exit(1)
print(f"{'ParaView' if paraview else 'meshio and MDAnalysis'} read {len(runs)} outputs "
      "as h5py does")
