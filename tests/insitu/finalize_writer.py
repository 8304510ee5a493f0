# A legacy Catalyst script that writes its extract only when Catalyst finalises it (as a writer
# that flushes at the end does), for insitu_failed_writes_stop_every_rank: each rank's last
# particles go to $GRAINFLOW_OUTPUT_DIR/final/particles_<rank>.vtp from Finalize(). A write that
# fails there must stop the run like any other failed write (exit 1, the file named).
import os

from vtkmodules.vtkCommonDataModel import vtkPolyData
from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter
from vtkmodules.vtkParallelCore import vtkMultiProcessController

FINAL_DIR = os.path.join(os.environ.get("GRAINFLOW_OUTPUT_DIR", "."), "final")
_last = vtkPolyData()  # the particles of the last call


def RequestDataDescription(datadescription):
    particles = datadescription.GetInputDescriptionByName("particles")
    particles.AllFieldsOn()
    particles.GenerateMeshOn()


def DoCoProcessing(datadescription):
    _last.ShallowCopy(datadescription.GetInputDescriptionByName("particles").GetGrid())


def Finalize():
    controller = vtkMultiProcessController.GetGlobalController()
    rank = controller.GetLocalProcessId() if controller else 0
    os.makedirs(FINAL_DIR, exist_ok=True)
    writer = vtkXMLPolyDataWriter()
    writer.SetInputData(_last)
    writer.SetFileName(os.path.join(FINAL_DIR, "particles_%d.vtp" % rank))
    writer.Write()
