"""Open a run's results.xdmf in ParaView (pvbatch) and print what it sees: time steps, blocks,
point and cell counts, point fields. Needs Debian's paraview and python3-paraview; headless:

    xvfb-run -a pvbatch tools/paraview_check.py runs/default/results.xdmf
"""
from paraview.simple import *
import sys
r = XDMFReader(FileNames=[sys.argv[1]])
r.UpdatePipelineInformation()
print("times", list(r.TimestepValues)[:5], "count", len(r.TimestepValues))
r.UpdatePipeline(r.TimestepValues[-1])
d = servermanager.Fetch(r)
print("class", d.GetClassName(), "blocks", d.GetNumberOfBlocks())
for i in range(d.GetNumberOfBlocks()):
    b = d.GetBlock(i)
    name = d.GetMetaData(i).Get(d.NAME()) if d.GetMetaData(i) else "?"
    print(" block", i, name, b.GetClassName() if b else None, b.GetNumberOfPoints() if b else 0, b.GetNumberOfCells() if b else 0,
          [b.GetPointData().GetArrayName(k) for k in range(b.GetPointData().GetNumberOfArrays())] if b else [])
