# grainflow built-in Catalyst pipeline "layers" (legacy coprocessing script, ParaView 5.11).
#
# A section through the hopper: the particles behind its vertical mid-plane (the front half is
# cut away, so that the interior shows) drawn as spheres of their own radius (Point Gaussian),
# coloured by layer (the layers are assigned by height when the bed has settled), inside the
# hopper's walls drawn translucent (the gate only while it is closed). The camera frames where
# the grains are: the walls' full width, from the walls' bottom (the collecting box, where the
# stream lands) up to the top of the bed. It follows the settling bed until the gate opens and
# stays fixed from then on, so that the discharge's frames line up in a movie. Simulated time
# and discharged mass are overlaid large enough to read across a lecture room.
#
# Inputs (channels the grainflow adaptor hands over): "particles" (arrays radius, layer; field
# data time_s, layer_count, particles_bounds, discharged_mass_kg and gate_open_time_s when the
# case has them), "walls" (field data walls_bounds). Output: one PNG per call,
# $GRAINFLOW_OUTPUT_DIR/images/layers/layers_<step>.png (step padded to 6 digits), of
# $GRAINFLOW_IMAGE_SIZE (WIDTHxHEIGHT) pixels. The adaptor decides when it is called (the
# case's [insitu] interval); this script renders at every call.
import math
import os

from paraview import coprocessing
from paraview.simple import *  # noqa: F401,F403 (the coprocessing idiom)

NAME = "layers"
OUTPUT_DIR = os.environ.get("GRAINFLOW_OUTPUT_DIR", ".")
IMAGE_SIZE = [int(n) for n in os.environ.get("GRAINFLOW_IMAGE_SIZE", "1280x720").split("x")]
CASE_NAME = os.environ.get("GRAINFLOW_CASE_NAME", "")
IMAGE_FILE = os.path.join(OUTPUT_DIR, "images", NAME, NAME + "_%t.png")
PNG_COMPRESSION = 3  # zlib level: files a tenth of the raw size for a few ms on rank 0

BACKGROUND = [0.20, 0.21, 0.26]  # dark blue-grey: no layer's hue, not black
WALL_COLOR = [0.85, 0.87, 0.90]
# Categorical colours, neighbours far apart in hue: blue, orange, green, red, purple, yellow,
# cyan, pink, lime, brown, then again.
LAYER_COLORS = [
    [0.12, 0.47, 0.91],
    [1.00, 0.50, 0.05],
    [0.17, 0.68, 0.17],
    [0.86, 0.13, 0.15],
    [0.58, 0.36, 0.82],
    [0.93, 0.82, 0.10],
    [0.09, 0.78, 0.85],
    [0.95, 0.40, 0.75],
    [0.55, 0.85, 0.20],
    [0.62, 0.42, 0.27],
]
ELEVATION_DEG = 12.0  # the camera looks slightly down on the hopper
BED_MARGIN = 0.08  # of the frame's height, above the highest grain


def _field(grid, name, default):
    array = grid.GetFieldData().GetArray(name) if grid else None
    if array is None:
        return default
    n = array.GetNumberOfTuples() * array.GetNumberOfComponents()
    values = [array.GetValue(i) for i in range(n)]
    return values if n > 1 else values[0]


def _grid(datadescription, channel):
    description = datadescription.GetInputDescriptionByName(channel)
    return description.GetGrid() if description else None


def _frame(view, bounds, aspect):
    """Fixed camera: front view (looking along +y), tilted down, parallel projection."""
    center = [0.5 * (bounds[2 * k] + bounds[2 * k + 1]) for k in range(3)]
    size = [bounds[2 * k + 1] - bounds[2 * k] for k in range(3)]
    tilt = math.radians(ELEVATION_DEG)
    distance = 4.0 * max(size)
    view.CameraFocalPoint = center
    view.CameraPosition = [
        center[0],
        center[1] - distance * math.cos(tilt),
        center[2] + distance * math.sin(tilt),
    ]
    view.CameraViewUp = [0.0, math.sin(tilt), math.cos(tilt)]
    view.CameraParallelProjection = 1
    # Projected height and width of the box, with a margin.
    height = size[2] * math.cos(tilt) + size[1] * math.sin(tilt)
    view.CameraParallelScale = 0.53 * max(height, size[0] / aspect)


def _grain_frame(walls_bounds, grid):
    """Bounds to frame: the walls' x and y, z from the walls' bottom to the highest grain (the
    walls' top when no grain is known)."""
    grains = _field(grid, "particles_bounds", None)
    bounds = list(walls_bounds)
    if isinstance(grains, list) and grains[5] >= grains[4]:
        radius = _field(grid, "diameter_range_m", [0, 0])[1] / 2
        top = min(walls_bounds[5], grains[5] + radius)
        bounds[5] = top + BED_MARGIN * (top - walls_bounds[4])
    return bounds


def CreateCoProcessor():
    def _CreatePipeline(coprocessor, datadescription):
        class Pipeline:
            particles_grid = _grid(datadescription, "particles")
            walls_grid = _grid(datadescription, "walls")
            layer_count = int(_field(particles_grid, "layer_count", 1))
            bounds = _field(walls_grid, "walls_bounds", None)
            if not isinstance(bounds, list) or bounds[1] <= bounds[0]:
                bounds = _field(walls_grid, "domain_bounds", [0, 1, 0, 1, 0, 1])

            view = CreateView("RenderView")
            view.ViewSize = IMAGE_SIZE
            view.OrientationAxesVisibility = 0
            view.UseColorPaletteForBackground = 0
            view.Background = BACKGROUND
            coprocessor.RegisterView(
                view,
                filename=IMAGE_FILE,
                freq=1,
                fittoscreen=0,
                magnification=1,
                width=IMAGE_SIZE[0],
                height=IMAGE_SIZE[1],
                compression=PNG_COMPRESSION,
            )
            # DoCoProcessing frames the camera at every call until the gate has opened.
            framed_for_good = False

            # Particles behind the mid-plane y = centre (the camera looks along +y).
            particles = coprocessor.CreateProducer(datadescription, "particles")
            section = Clip(Input=particles)
            section.ClipType = "Plane"
            section.ClipType.Origin = [0.0, 0.5 * (bounds[2] + bounds[3]), 0.0]
            section.ClipType.Normal = [0.0, -1.0, 0.0]
            section.Crinkleclip = 1  # whole particles, not cut vertices
            section.Invert = 0  # keep the side the normal points away from: y above the plane
            spheres = Show(section, view, "GeometryRepresentation")
            spheres.SetRepresentationType("Point Gaussian")
            spheres.ShaderPreset = "Sphere"
            spheres.ScaleByArray = 1
            spheres.SetScaleArray = ["POINTS", "radius"]
            spheres.UseScaleFunction = 0  # the radius array is the sphere's radius
            spheres.GaussianRadius = 1.0
            ColorBy(spheres, ("POINTS", "layer"))
            lut = GetColorTransferFunction("layer")
            lut.InterpretValuesAsCategories = 1
            annotations, colors = [], []
            for layer in range(layer_count):
                annotations += [str(layer), "layer %d" % layer]
                colors += LAYER_COLORS[layer % len(LAYER_COLORS)]
            lut.Annotations = annotations
            lut.IndexedColors = colors
            spheres.SetScalarBarVisibility(view, True)
            bar = GetScalarBar(lut, view)
            bar.Title = "layer (by settled height)"
            bar.ComponentTitle = ""
            bar.TitleColor = WALL_COLOR
            bar.LabelColor = WALL_COLOR
            bar.WindowLocation = "Upper Right Corner"

            # Walls: translucent faces and opaque edges, so their shape reads at a glance.
            walls = coprocessor.CreateProducer(datadescription, "walls")
            faces = Show(walls, view, "GeometryRepresentation")
            faces.SetRepresentationType("Surface")
            faces.ColorArrayName = ["POINTS", ""]
            faces.AmbientColor = WALL_COLOR
            faces.DiffuseColor = WALL_COLOR
            faces.Opacity = 0.18
            edges = Show(FeatureEdges(Input=walls), view, "GeometryRepresentation")
            edges.ColorArrayName = ["POINTS", ""]
            edges.AmbientColor = WALL_COLOR
            edges.DiffuseColor = WALL_COLOR
            edges.LineWidth = 1.5

            title = Text()
            title_display = Show(title, view)
            title_display.WindowLocation = "Upper Left Corner"
            title_display.Justification = "Left"
            title_display.FontSize = max(12, IMAGE_SIZE[1] // 40)
            title_display.Color = WALL_COLOR

            # Time and discharged mass, for a room: large, lower left.
            overlay = Text()
            overlay_display = Show(overlay, view)
            overlay_display.WindowLocation = "Lower Left Corner"
            overlay_display.Justification = "Left"
            overlay_display.FontSize = max(16, IMAGE_SIZE[1] // 22)
            overlay_display.Bold = 1
            overlay_display.Color = WALL_COLOR

        return Pipeline()

    class CoProcessor(coprocessing.CoProcessor):
        def CreatePipeline(self, datadescription):
            self.Pipeline = _CreatePipeline(self, datadescription)

    coprocessor = CoProcessor()
    coprocessor.SetUpdateFrequencies({"particles": [1], "walls": [1]})
    coprocessor.SetInitialOutputOptions(0, False)
    return coprocessor


coprocessor = CreateCoProcessor()
coprocessor.EnableLiveVisualization(False, 1)


def RequestDataDescription(datadescription):
    """Which channels this call needs (called by Catalyst before DoCoProcessing)."""
    if datadescription.GetForceOutput():
        for i in range(datadescription.GetNumberOfInputDescriptions()):
            datadescription.GetInputDescription(i).AllFieldsOn()
            datadescription.GetInputDescription(i).GenerateMeshOn()
        return
    coprocessor.LoadRequestedData(datadescription)


def DoCoProcessing(datadescription):
    """Renders this call's image."""
    coprocessor.UpdateProducers(datadescription)
    pipeline = coprocessor.Pipeline
    grid = _grid(datadescription, "particles")
    time_s = datadescription.GetTime()
    if not pipeline.framed_for_good:
        _frame(pipeline.view, _grain_frame(pipeline.bounds, grid), IMAGE_SIZE[0] / IMAGE_SIZE[1])
        opened = _field(grid, "gate_open_time_s", None)
        pipeline.framed_for_good = opened is not None and time_s >= opened
    caption = "step %d   %d particles" % (
        datadescription.GetTimeStep(),
        int(_field(grid, "particles_total", 0)),
    )
    pipeline.title.Text = (CASE_NAME + "   " if CASE_NAME else "") + caption
    overlay = "t = %.3f s" % time_s
    mass = _field(grid, "discharged_mass_kg", None)
    if mass is not None:
        overlay += "   discharged %.3f kg" % mass
    pipeline.overlay.Text = overlay
    coprocessor.WriteData(datadescription)
    coprocessor.WriteImages(datadescription, rescale_lookuptable=False, padding_amount=6)
