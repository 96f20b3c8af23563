"""Draws one snapshot of a run with ParaView, headless: the grains as discs coloured by their
speed, the contacts as lines between the centres coloured by F / F_h. Run it with ParaView's
Python (Debian's `paraview` and `python3-paraview` packages) under a virtual display:

    xvfb-run -a pvpython examples/paraview_snapshot.py RUN.xmf --theta 18 --out snapshot.png

RUN.xmf is the XDMF description of a run file (`GET /runs/{id}/data.xmf`, saved beside
`GET /runs/{id}/data.h5`; `granular run --out RUN.h5` writes RUN.xmf beside RUN.h5). The same
steps in ParaView's window: open RUN.xmf with the "XDMF Reader", extract the two blocks,
colour "grains" by velocity (Magnitude) in the Point Gaussian representation scaled by radius,
threshold "contacts" on crosses_seam = 0 and colour them by F_over_F_h.
"""
import argparse
import math
import os

from paraview import simple


def parse_arguments():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("xdmf", help="the run's .xmf (its .h5 beside it)")
    parser.add_argument("--theta", type=float, default=None,
                        help="slope in degrees: the snapshot nearest to it (default the last)")
    parser.add_argument("--x-range", type=float, nargs=2, metavar=("X0", "X1"), default=None,
                        help="the part of the bed to frame, in D (default the whole width)")
    parser.add_argument("--out", default="snapshot.png")
    parser.add_argument("--width", type=int, default=1600, help="picture width in pixels")
    return parser.parse_args()


def legend(bar, title, position):
    """A horizontal colour bar in black type, readable on the white background."""
    bar.Title = title
    bar.ComponentTitle = ""
    bar.Orientation = "Horizontal"
    bar.WindowLocation = "Any Location"
    bar.Position = position
    bar.ScalarBarLength = 0.4
    bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]
    bar.TitleFontSize = bar.LabelFontSize = 16
    bar.Visibility = 1


def main():
    args = parse_arguments()
    # The legacy XDMF reader: unlike the Xdmf3 readers it gives the grains vertex cells, so
    # that every representation draws them. Xdmf3's readers resolve a relative file name
    # against the wrong folder: always pass an absolute path.
    reader = simple.XDMFReader(FileNames=[os.path.abspath(args.xdmf)])
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    if not times:
        raise SystemExit(f"{args.xdmf}: no snapshot")
    time = times[-1] if args.theta is None else min(times, key=lambda t: abs(t - args.theta))

    view = simple.CreateView("RenderView")
    view.ViewTime = time
    view.OrientationAxesVisibility = 0
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView 5.10 and later: the background is the palette's unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    # The grains: speed = |v| in D / sqrt(D / g), on a log scale (a quiet bed creeps at 1e-5,
    # an avalanche runs at 1).
    grains = simple.ExtractBlock(Input=reader, Selectors=["/Root/grains"])
    speed = simple.Calculator(Input=grains, ResultArrayName="speed",
                              Function="max(mag(velocity), 1e-7)")
    shown = simple.Show(speed, view)
    shown.SetRepresentationType("Point Gaussian")
    shown.ShaderPreset = "Plain circle"
    shown.ScaleByArray = 1
    shown.SetScaleArray = ["POINTS", "radius"]
    shown.ScaleTransferFunction.RescaleTransferFunction(0.0, 1.0)
    shown.ScaleTransferFunction.Points = [0.0, 0.0, 0.5, 0.0, 1.0, 1.0, 0.5, 0.0]
    shown.GaussianRadius = 1.0
    simple.ColorBy(shown, ("POINTS", "speed"))
    speed.UpdatePipeline(time)
    speeds = speed.PointData["speed"].GetRange()  # of the snapshot drawn
    grain_colours = simple.GetColorTransferFunction("speed")
    grain_colours.ApplyPreset("Blues", True)
    grain_colours.InvertTransferFunction()  # at rest pale, fast dark: the lines stay visible
    grain_colours.UseLogScale = 1
    grain_colours.RescaleTransferFunction(max(speeds[0], 1e-7), max(speeds[1], 1e-6))
    legend(simple.GetScalarBar(grain_colours, view), "grain speed, D/sqrt(D/g)", [0.05, 0.02])

    # The contacts: a line across the periodic seam would span the bed; leave those out.
    contacts = simple.ExtractBlock(Input=reader, Selectors=["/Root/contacts"])
    inside = simple.Threshold(Input=contacts, Scalars=["CELLS", "crosses_seam"],
                              LowerThreshold=0, UpperThreshold=0)
    lines = simple.Show(inside, view)
    lines.SetRepresentationType("Surface")
    lines.LineWidth = 2.0
    simple.ColorBy(lines, ("CELLS", "F_over_F_h"))
    force_colours = simple.GetColorTransferFunction("F_over_F_h")
    force_colours.ApplyPreset("Reds", True)
    force_colours.InvertTransferFunction()  # the strong chains dark
    force_colours.RescaleTransferFunction(0.0, 3.0)
    legend(simple.GetScalarBar(force_colours, view), "contact force F / F_h", [0.55, 0.02])

    # Frame the bed (or the part asked for) in a parallel projection, x downhill, y up.
    bounds = speed.GetDataInformation().GetBounds()
    x0, x1 = args.x_range if args.x_range else (bounds[0], bounds[1])
    y0, y1 = bounds[2], bounds[3]
    # Room under the bed for the two colour bars.
    y0 -= 0.35 * (y1 - y0)
    height = max(1, int(args.width * (y1 - y0) / max(x1 - x0, 1e-9) * 1.05))
    view.ViewSize = [args.width, height]
    simple.Render(view)  # the first render resets the camera: frame after it
    view.CameraParallelProjection = 1
    view.CameraPosition = [0.5 * (x0 + x1), 0.5 * (y0 + y1), 100.0]
    view.CameraFocalPoint = [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.CameraParallelScale = 0.5 * (y1 - y0) * 1.05
    simple.Render(view)
    simple.SaveScreenshot(args.out, view, ImageResolution=[args.width, height])
    print(f"{args.out}: theta {time:.3f} deg, {math.ceil(x1 - x0)} D wide")


if __name__ == "__main__":
    main()
