"""Run by pvbatch (tests/check_readers.py --paraview): opens an XDMF file with ParaView's default
reader for it and stores the reader's name, times, points, nodes per cell and every point array
of every time step in an .npz file. Usage: pvbatch paraview_dump.py FILE.xdmf OUT.npz"""
import sys

import numpy as np
from paraview.simple import OpenDataFile
from vtkmodules.util.numpy_support import vtk_to_numpy

xdmf, out = sys.argv[1:3]
reader = OpenDataFile(xdmf)
arrays = {"reader": np.array(reader.GetXMLName()), "times": np.array(reader.TimestepValues)}
for k, t in enumerate(reader.TimestepValues):
    # The reader's own output at exactly this time (pvbatch runs it in this process;
    # servermanager.Fetch would update at the animation time instead).
    reader.UpdatePipeline(t)
    data = reader.GetClientSideObject().GetOutputDataObject(0)
    if k == 0:
        arrays["points"] = vtk_to_numpy(data.GetPoints().GetData()).copy()
        arrays["nodes"] = np.array(data.GetCell(0).GetNumberOfPoints())
    pd = data.GetPointData()
    for i in range(pd.GetNumberOfArrays()):
        # A copy: vtk_to_numpy shares the array, which the next update frees.
        arrays[f"{k}/{pd.GetArrayName(i)}"] = vtk_to_numpy(pd.GetArray(i)).copy()
np.savez(out, **arrays)
