# script-version: 2.0
# A version-2 Catalyst script with a mistake that shows when it is imported (an undefined name),
# for the insitu_script_error_at_import test: the run must stop with exit code 2 and a message
# naming this file, on every rank, without hanging.
from paraview.simple import *

particles = PVTrivialProducer(registrationName='particles')
renderView1 = CreateView('RenderView')
display = Show(particles, renderView1, 'GeometryRepresentation')
display.Representation = 'Point Gaussian'
display.ColorArrayName = ['POINTS', undefined_array_name]  # the mistake

from paraview import catalyst
options = catalyst.Options()
