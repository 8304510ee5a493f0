# grainflow built-in Catalyst pipeline "extracts" (legacy coprocessing script, ParaView 5.11).
#
# Writes the three channels as ParaView files at every call, for opening in ParaView later:
#   $GRAINFLOW_OUTPUT_DIR/extracts/particles.pvd   particles (points; radius, velocity,
#                                                   angular_velocity, layer, rank, contacts, id)
#   $GRAINFLOW_OUTPUT_DIR/extracts/boxes.pvd       each rank's subdomain box (6 quads; cell data
#                                                   rank, particles, contacts, compute_time_s,
#                                                   comm_time_s, load)
#   $GRAINFLOW_OUTPUT_DIR/extracts/walls.pvd       the walls present at that time
# Each .pvd is a time index (simulated seconds) of parallel PolyData files, one per call:
# extracts/<channel>/<channel>_<step>.pvtp (step padded to 6 digits), whose pieces (one per
# rank, .vtp) the writer puts in the directory extracts/<channel>/<channel>_<step>/. The .pvd
# files are rewritten after every call, so they are complete even if the run stops early.
import os

from paraview import coprocessing
from paraview.simple import *  # noqa: F401,F403 (the coprocessing idiom)

OUTPUT_DIR = os.environ.get("GRAINFLOW_OUTPUT_DIR", ".")
EXTRACTS_DIR = os.path.join(OUTPUT_DIR, "extracts")
CHANNELS = ["particles", "boxes", "walls"]
PADDING = 6


def _is_root():
    from vtkmodules.vtkParallelCore import vtkMultiProcessController

    controller = vtkMultiProcessController.GetGlobalController()
    return controller is None or controller.GetLocalProcessId() == 0


def _write_pvd(channel, entries):
    """The time index of one channel: entries are (time_s, path relative to EXTRACTS_DIR)."""
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for time_s, path in entries:
        lines.append('    <DataSet timestep="%.9g" group="" part="0" file="%s"/>' % (time_s, path))
    lines += ["  </Collection>", "</VTKFile>", ""]
    final = os.path.join(EXTRACTS_DIR, channel + ".pvd")
    scratch = final + ".part"
    try:
        with open(scratch, "w") as f:
            f.write("\n".join(lines))
        os.replace(scratch, final)  # a reader never sees a half-written index
    except OSError as error:
        # A full disk fails the write or the close, whose error names no file: name it.
        raise OSError(error.errno, error.strerror, error.filename or scratch) from None


def CreateCoProcessor():
    def _CreatePipeline(coprocessor, datadescription):
        class Pipeline:
            writers = {}
            for channel in CHANNELS:
                producer = coprocessor.CreateProducer(datadescription, channel)
                writer = servermanager.writers.XMLPPolyDataWriter(Input=producer)
                writer.CompressorType = "LZ4"  # fast; positions compress little anyway
                coprocessor.RegisterWriter(
                    writer,
                    filename=os.path.join(EXTRACTS_DIR, channel, channel + "_%t.pvtp"),
                    freq=1,
                    paddingamount=PADDING,
                )
                writers[channel] = writer

        return Pipeline()

    class CoProcessor(coprocessing.CoProcessor):
        def CreatePipeline(self, datadescription):
            self.Pipeline = _CreatePipeline(self, datadescription)

    coprocessor = CoProcessor()
    coprocessor.SetUpdateFrequencies({channel: [1] for channel in CHANNELS})
    coprocessor.SetInitialOutputOptions(0, False)
    return coprocessor


coprocessor = CreateCoProcessor()
coprocessor.EnableLiveVisualization(False, 1)
_index = {channel: [] for channel in CHANNELS}  # what each .pvd lists so far


def RequestDataDescription(datadescription):
    """Which channels this call needs (called by Catalyst before DoCoProcessing)."""
    if datadescription.GetForceOutput():
        for i in range(datadescription.GetNumberOfInputDescriptions()):
            datadescription.GetInputDescription(i).AllFieldsOn()
            datadescription.GetInputDescription(i).GenerateMeshOn()
        return
    coprocessor.LoadRequestedData(datadescription)


def DoCoProcessing(datadescription):
    """Writes this call's files and brings the .pvd indexes up to date."""
    coprocessor.UpdateProducers(datadescription)
    coprocessor.WriteData(datadescription)
    if not _is_root():
        return
    step = str(datadescription.GetTimeStep()).rjust(PADDING, "0")
    for channel in CHANNELS:
        path = "%s/%s_%s.pvtp" % (channel, channel, step)
        if os.path.exists(os.path.join(EXTRACTS_DIR, path)):
            _index[channel].append((datadescription.GetTime(), path))
            _write_pvd(channel, _index[channel])
