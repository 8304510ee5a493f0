# script-version: 2.0
# Catalyst state generated using paraview version 5.11.0
#
# (Written by hand in the form ParaView 5.11's File > Save Catalyst State gives, for the
# insitu_v2_script test: the session opened extracts/particles.pvd, renamed the source to
# "particles" (the channel's name), showed it as Point Gaussian spheres scaled by radius and
# coloured by layer, and added a PNG extractor. Nothing below is grainflow-specific.)
import paraview
paraview.compatibility.major = 5
paraview.compatibility.minor = 11

#### import the simple module from the paraview
from paraview.simple import *
#### disable automatic camera reset on 'Show'
paraview.simple._DisableFirstRenderCameraReset()

# ----------------------------------------------------------------
# setup views used in the visualization
# ----------------------------------------------------------------

# get the material library
materialLibrary1 = GetMaterialLibrary()

# Create a new 'Render View'
renderView1 = CreateView('RenderView')
renderView1.ViewSize = [640, 480]
renderView1.AxesGrid = 'GridAxes3DActor'
renderView1.OrientationAxesVisibility = 0
renderView1.CenterOfRotation = [0.0, 0.0, 0.045]
renderView1.StereoType = 'Crystal Eyes'
renderView1.CameraPosition = [0.0, -0.4, 0.045]
renderView1.CameraFocalPoint = [0.0, 0.0, 0.045]
renderView1.CameraViewUp = [0.0, 0.0, 1.0]
renderView1.CameraFocalDisk = 1.0
renderView1.CameraParallelScale = 0.05
renderView1.CameraParallelProjection = 1
renderView1.UseColorPaletteForBackground = 0
renderView1.Background = [0.32, 0.34, 0.43]
renderView1.BackEnd = 'OSPRay raycaster'
renderView1.OSPRayMaterialLibrary = materialLibrary1

SetActiveView(None)

# ----------------------------------------------------------------
# setup view layouts
# ----------------------------------------------------------------

# create new layout object 'Layout #1'
layout1 = CreateLayout(name='Layout #1')
layout1.AssignView(0, renderView1)
layout1.SetSize(640, 480)

# ----------------------------------------------------------------
# restore active view
SetActiveView(renderView1)
# ----------------------------------------------------------------

# ----------------------------------------------------------------
# setup the data processing pipelines
# ----------------------------------------------------------------

# create a new 'PVTrivialProducer'
particles = PVTrivialProducer(registrationName='particles')

# ----------------------------------------------------------------
# setup the visualization in view 'renderView1'
# ----------------------------------------------------------------

# show data from particles
particlesDisplay = Show(particles, renderView1, 'GeometryRepresentation')

# get color transfer function/color map for 'layer'
layerLUT = GetColorTransferFunction('layer')
layerLUT.InterpretValuesAsCategories = 1
layerLUT.AnnotationsInitialized = 1
layerLUT.RGBPoints = [0.0, 0.231373, 0.298039, 0.752941, 1.5, 0.865003, 0.865003, 0.865003, 3.0, 0.705882, 0.0156863, 0.14902]
layerLUT.ScalarRangeInitialized = 1.0
layerLUT.Annotations = ['0', '0', '1', '1', '2', '2', '3', '3']
layerLUT.ActiveAnnotatedValues = ['0', '1', '2', '3']
layerLUT.IndexedColors = [0.12, 0.47, 0.91, 1.0, 0.5, 0.05, 0.17, 0.68, 0.17, 0.86, 0.13, 0.15]

# trace defaults for the display properties.
particlesDisplay.Representation = 'Point Gaussian'
particlesDisplay.ColorArrayName = ['POINTS', 'layer']
particlesDisplay.LookupTable = layerLUT
particlesDisplay.SelectTCoordArray = 'None'
particlesDisplay.SelectNormalArray = 'None'
particlesDisplay.SelectTangentArray = 'None'
particlesDisplay.OSPRayScaleArray = 'layer'
particlesDisplay.OSPRayScaleFunction = 'PiecewiseFunction'
particlesDisplay.SelectOrientationVectors = 'velocity'
particlesDisplay.ScaleFactor = 0.005
particlesDisplay.SelectScaleArray = 'radius'
particlesDisplay.GlyphType = 'Arrow'
particlesDisplay.GlyphTableIndexArray = 'radius'
particlesDisplay.GaussianRadius = 1.0
particlesDisplay.ShaderPreset = 'Sphere'
particlesDisplay.SetScaleArray = ['POINTS', 'radius']
particlesDisplay.ScaleTransferFunction = 'PiecewiseFunction'
particlesDisplay.OpacityArray = ['POINTS', 'radius']
particlesDisplay.OpacityTransferFunction = 'PiecewiseFunction'
particlesDisplay.DataAxesGrid = 'GridAxesRepresentation'
particlesDisplay.PolarAxes = 'PolarAxesRepresentation'
particlesDisplay.ScaleByArray = 1
particlesDisplay.UseScaleFunction = 0

# ----------------------------------------------------------------
# setup color maps and opacity mapes used in the visualization
# note: the Get..() functions create a new object, if needed
# ----------------------------------------------------------------

# get opacity transfer function/opacity map for 'layer'
layerPWF = GetOpacityTransferFunction('layer')
layerPWF.Points = [0.0, 0.0, 0.5, 0.0, 3.0, 1.0, 0.5, 0.0]
layerPWF.ScalarRangeInitialized = 1

# ----------------------------------------------------------------
# setup extractors
# ----------------------------------------------------------------

# create extractor
pNG1 = CreateExtractor('PNG', renderView1, registrationName='PNG1')
# trace defaults for the extractor.
pNG1.Trigger = 'TimeStep'

# init the 'PNG' selected for 'Writer'
pNG1.Writer.FileName = 'RenderView1_{timestep:06d}{camera}.png'
pNG1.Writer.ImageResolution = [640, 480]
pNG1.Writer.Format = 'PNG'

# ----------------------------------------------------------------
# restore active source
SetActiveSource(pNG1)
# ----------------------------------------------------------------

# ------------------------------------------------------------------------------
# Catalyst options
from paraview import catalyst
options = catalyst.Options()
options.ExtractsOutputDirectory = 'v2_extracts'
options.GlobalTrigger = 'TimeStep'
options.CatalystLiveTrigger = 'TimeStep'

# ------------------------------------------------------------------------------
if __name__ == '__main__':
    from paraview.simple import SaveExtractsUsingCatalystOptions
    # Code for non in-situ environments; if executing in post-processing
    # i.e. non-Catalyst mode, let's generate extracts using Catalyst options
    SaveExtractsUsingCatalystOptions(options)
