# A legacy ("coprocessing") Catalyst script that imports cleanly but fails when Catalyst first
# calls it (a property that does not exist), for the insitu_script_error_at_run test: the run
# must stop with exit code 2 and a message naming this file, on every rank, without hanging.
from paraview import coprocessing
from paraview.simple import *  # noqa: F401,F403


def CreateCoProcessor():
    def _CreatePipeline(coprocessor, datadescription):
        class Pipeline:
            particles = coprocessor.CreateProducer(datadescription, "particles")
            view = CreateView("RenderView")
            display = Show(particles, view, "GeometryRepresentation")
            display.NoSuchProperty = 1  # the mistake

        return Pipeline()

    class CoProcessor(coprocessing.CoProcessor):
        def CreatePipeline(self, datadescription):
            self.Pipeline = _CreatePipeline(self, datadescription)

    coprocessor = CoProcessor()
    coprocessor.SetUpdateFrequencies({"particles": [1]})
    return coprocessor


coprocessor = CreateCoProcessor()


def RequestDataDescription(datadescription):
    coprocessor.LoadRequestedData(datadescription)


def DoCoProcessing(datadescription):
    coprocessor.UpdateProducers(datadescription)
