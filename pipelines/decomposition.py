# grainflow built-in Catalyst pipeline "decomposition" (legacy coprocessing script, ParaView 5.11).
#
# How the domain is split over the MPI ranks: every particle (a flat square of the mean
# diameter) coloured by the rank that owns it, and every rank's subdomain box drawn as a
# wireframe in the rank's colour, labelled with the rank, its particles, its contacts and its
# load (its compute time per step over the mean of all ranks', since the previous call). As
# dynamic load balancing moves the planes, the boxes move from frame to frame. The hopper's
# walls are drawn as thin grey edges for orientation. Front view (looking along +y) with a
# parallel projection, so that the planes appear as straight lines; the camera is fixed on the
# domain's bounds.
#
# Inputs (channels the grainflow adaptor hands over): "particles" (array rank; field data
# diameter_range_m), "boxes" (one box per rank; field data box_bounds, box_particles,
# box_contacts, box_load, imbalance, rebalances, grid), "walls" (field data domain_bounds).
# Output: one PNG per call, $GRAINFLOW_OUTPUT_DIR/images/decomposition/decomposition_<step>.png
# (step padded to 6 digits), of $GRAINFLOW_IMAGE_SIZE (WIDTHxHEIGHT) pixels.
import os

from paraview import coprocessing
from paraview.simple import *  # noqa: F401,F403 (the coprocessing idiom)

NAME = "decomposition"
OUTPUT_DIR = os.environ.get("GRAINFLOW_OUTPUT_DIR", ".")
IMAGE_SIZE = [int(n) for n in os.environ.get("GRAINFLOW_IMAGE_SIZE", "1280x720").split("x")]
CASE_NAME = os.environ.get("GRAINFLOW_CASE_NAME", "")
IMAGE_FILE = os.path.join(OUTPUT_DIR, "images", NAME, NAME + "_%t.png")
PNG_COMPRESSION = 3  # zlib level: files a tenth of the raw size for a few ms on rank 0

BACKGROUND = [0.20, 0.21, 0.26]
TEXT_COLOR = [0.90, 0.91, 0.93]
WALL_COLOR = [0.62, 0.64, 0.68]
# Categorical rank colours (as the layers'): blue, orange, green, red, purple, yellow, cyan,
# pink, lime, brown, then again.
RANK_COLORS = [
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
LABEL_SPACE = 0.9  # room right of the domain for the labels of slab boxes, in domain widths


def _field(grid, name):
    """A field-data array as a list of tuples (lists), or None."""
    array = grid.GetFieldData().GetArray(name) if grid else None
    if array is None:
        return None
    c = array.GetNumberOfComponents()
    return [
        [array.GetComponent(t, k) for k in range(c)] for t in range(array.GetNumberOfTuples())
    ]


def _flat(grid, name, default):
    """All values of a field-data array in one list, or default."""
    rows = _field(grid, name)
    return [v for row in rows for v in row] if rows else default


def _grid(datadescription, channel):
    description = datadescription.GetInputDescriptionByName(channel)
    return description.GetGrid() if description else None


def _number_of_ranks():
    from vtkmodules.vtkParallelCore import vtkMultiProcessController

    controller = vtkMultiProcessController.GetGlobalController()
    return controller.GetNumberOfProcesses() if controller else 1


def _label_anchor(box, domain, slabs_span_x):
    """Where a box's label goes (x, z): right of the domain for boxes spanning it in x, else
    inside the box, at its middle height."""
    z = 0.5 * (box[4] + box[5])
    if slabs_span_x:
        return domain[1] + 0.08 * (domain[1] - domain[0]), z
    return box[0] + 0.06 * (box[1] - box[0]), z


def _to_screen(view, x, z, text_height):
    """Normalised viewport position of the lower-left corner of a text block centred
    vertically on the world point (x, z), for the fixed front view of _frame."""
    focal = view.CameraFocalPoint
    half_height = view.CameraParallelScale
    aspect = float(IMAGE_SIZE[0]) / IMAGE_SIZE[1]
    sx = 0.5 + 0.5 * (x - focal[0]) / (half_height * aspect)
    sy = 0.5 + 0.5 * (z - focal[2]) / half_height - 0.5 * text_height
    return [min(max(sx, 0.0), 0.95), sy]


def _spread(placed):
    """Moves labels in one column ([position, height, display], lowest first after sorting)
    apart so that none overlaps the next, keeping them inside the image."""
    placed.sort(key=lambda p: p[0][1])
    for below, above in zip(placed, placed[1:]):
        above[0][1] = max(above[0][1], below[0][1] + below[1])
    overflow = placed[-1][0][1] + placed[-1][1] - 1.0 if placed else 0.0
    if overflow > 0:
        for p in placed:
            p[0][1] -= overflow
        for below, above in reversed(list(zip(placed, placed[1:]))):
            below[0][1] = min(below[0][1], above[0][1] - below[1])


def _frame(view, domain, aspect, slabs_span_x):
    width = domain[1] - domain[0]
    right = domain[1] + (LABEL_SPACE * width if slabs_span_x else 0.0)
    center = [0.5 * (domain[0] + right), 0.5 * (domain[2] + domain[3]),
              0.5 * (domain[4] + domain[5])]
    distance = 4.0 * max(right - domain[0], domain[5] - domain[4])
    view.CameraFocalPoint = center
    view.CameraPosition = [center[0], center[1] - distance, center[2]]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    view.CameraParallelProjection = 1
    view.CameraParallelScale = 0.54 * max(domain[5] - domain[4], (right - domain[0]) / aspect)


def CreateCoProcessor():
    def _CreatePipeline(coprocessor, datadescription):
        class Pipeline:
            ranks = _number_of_ranks()
            walls_grid = _grid(datadescription, "walls")
            domain = _flat(walls_grid, "domain_bounds", [0.0, 1.0] * 3)
            grid = _field(_grid(datadescription, "boxes"), "grid")
            slabs_span_x = grid is None or int(grid[0][0]) == 1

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
            _frame(view, domain, float(IMAGE_SIZE[0]) / IMAGE_SIZE[1], slabs_span_x)

            annotations, colors = [], []
            for r in range(ranks):
                annotations += [str(r), "rank %d" % r]
                colors += RANK_COLORS[r % len(RANK_COLORS)]
            lut = GetColorTransferFunction("rank")
            lut.InterpretValuesAsCategories = 1
            lut.Annotations = annotations
            lut.IndexedColors = colors

            # Flat squares of the mean diameter at this fixed camera, not shaded spheres: Point
            # Gaussian would make ParaView redistribute the particles over the ranks for ordered
            # compositing at every call (0.55 s an image at 100 000 particles, against 0.22 s),
            # and points drawn as sphere imposters lose their depth in Mesa, so vanish when the
            # ranks' images are composited. At a few pixels a particle the squares read alike.
            particles = coprocessor.CreateProducer(datadescription, "particles")
            diameters = _flat(_grid(datadescription, "particles"), "diameter_range_m", [0.0])
            pixels_per_m = IMAGE_SIZE[1] / (2.0 * view.CameraParallelScale)
            spheres = Show(particles, view, "GeometryRepresentation")
            spheres.SetRepresentationType("Points")
            spheres.RenderPointsAsSpheres = 0
            spheres.PointSize = max(2.0, pixels_per_m * sum(diameters) / len(diameters))
            ColorBy(spheres, ("POINTS", "rank"))
            spheres.SetScalarBarVisibility(view, False)

            boxes = coprocessor.CreateProducer(datadescription, "boxes")
            outlines = Show(boxes, view, "GeometryRepresentation")
            outlines.SetRepresentationType("Wireframe")
            ColorBy(outlines, ("CELLS", "rank"))
            outlines.LineWidth = 3.0
            outlines.SetScalarBarVisibility(view, False)

            walls = coprocessor.CreateProducer(datadescription, "walls")
            edges = Show(FeatureEdges(Input=walls), view, "GeometryRepresentation")
            edges.ColorArrayName = ["POINTS", ""]
            edges.AmbientColor = WALL_COLOR
            edges.DiffuseColor = WALL_COLOR
            edges.LineWidth = 1.0

            # One label per rank, updated at every call (DoCoProcessing). Screen-space text:
            # drawn after the ranks' images are composited (3D text would need ordered
            # compositing).
            labels = []
            for r in range(ranks):
                text = Text(Text="rank %d" % r)
                shown = Show(text, view)
                shown.WindowLocation = "Any Location"
                shown.Justification = "Left"
                shown.FontSize = max(11, IMAGE_SIZE[1] // 40)
                shown.Color = RANK_COLORS[r % len(RANK_COLORS)]
                shown.Bold = 1
                labels.append((text, shown))

            title = Text()
            title_display = Show(title, view)
            title_display.WindowLocation = "Upper Left Corner"
            title_display.Justification = "Left"
            title_display.FontSize = max(12, IMAGE_SIZE[1] // 40)
            title_display.Color = TEXT_COLOR

        return Pipeline()

    class CoProcessor(coprocessing.CoProcessor):
        def CreatePipeline(self, datadescription):
            self.Pipeline = _CreatePipeline(self, datadescription)

    coprocessor = CoProcessor()
    coprocessor.SetUpdateFrequencies({"particles": [1], "boxes": [1], "walls": [1]})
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
    """Updates the labels from this call's boxes and renders the image."""
    coprocessor.UpdateProducers(datadescription)
    pipeline = coprocessor.Pipeline
    boxes = _grid(datadescription, "boxes")
    bounds = _field(boxes, "box_bounds") or []
    particles = _field(boxes, "box_particles") or []
    contacts = _field(boxes, "box_contacts") or []
    load = _field(boxes, "box_load") or []
    # Label positions in the image, then spread apart where thin boxes would stack them.
    placed = []
    for r, (text, shown) in enumerate(pipeline.labels):
        if r >= len(bounds):
            break
        text.Text = "rank %d\n%d particles\n%d contacts\nload %.2f" % (
            r, int(particles[r][0]), int(contacts[r][0]), load[r][0])
        x, z = _label_anchor(bounds[r], pipeline.domain, pipeline.slabs_span_x)
        height = 4 * 1.25 * shown.FontSize / IMAGE_SIZE[1]
        placed.append([_to_screen(pipeline.view, x, z, height), height, shown])
    if pipeline.slabs_span_x:
        _spread(placed)
    for position, _, shown in placed:
        shown.Position = position
    imbalance = (_field(boxes, "imbalance") or [[1.0]])[0][0]
    rebalances = int((_field(boxes, "rebalances") or [[0]])[0][0])
    grid = _field(boxes, "grid")
    grid_text = "%dx%dx%d" % tuple(int(g) for g in grid[0]) if grid else "?"
    first_line = "%st = %.3f s   step %d" % (
        CASE_NAME + "   " if CASE_NAME else "",
        datadescription.GetTime(),
        datadescription.GetTimeStep(),
    )
    second_line = "%d ranks (%s)   imbalance %.2f   %d rebalances" % (
        pipeline.ranks, grid_text, imbalance, rebalances)
    pipeline.title.Text = first_line + "\n" + second_line
    coprocessor.WriteData(datadescription)
    coprocessor.WriteImages(datadescription, rescale_lookuptable=False, padding_amount=6)
