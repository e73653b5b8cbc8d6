"""``dmpmanifold detect-landing``: find the ball in an overhead image, report where it landed.

Examples::

    dmpmanifold detect-landing --calibrate marks.csv --camera-position-m 1.25 0 3 --image-size-px 800 600 --out cal.json
    dmpmanifold detect-landing frame.png --calibration cal.json --json
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from ._commands import COMMAND_HELP
from ._common import print_json


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "detect-landing",
        help=COMMAND_HELP["detect-landing"],
        description=(
            "Find the red ball on the green mat by colour (band-pass of the green and red planes, "
            "elliptical dilation, connected components) and print its sub-pixel centroid; with "
            "--calibration also the floor contact point and landing radius/angle, corrected for "
            "the ball's parallax. --calibrate POINTS.csv (columns u_px,v_px,x_m,y_m) --out CAL.json "
            "fits and writes a calibration file."
        ),
    )
    p.add_argument("image", nargs="?", metavar="IMAGE", help="image file (PNG, JPEG, ...)")
    p.add_argument("--calibration", metavar="CAL.json", help="calibration file (pixel -> floor homography)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--no-parallax", action="store_true",
                   help="skip the ball-height parallax correction (needed if the calibration has no camera position)")
    p.add_argument("--ball-radius-m", type=float, default=None,
                   help="ball radius [m], within 0.005 .. 0.2 (default 0.026)")
    det = p.add_argument_group("detector")
    det.add_argument("--green-band", type=int, nargs=2, metavar=("LO", "HI"), default=(2, 100),
                     help="green values kept, inclusive, within 0 .. 255 (default 2 100)")
    det.add_argument("--red-band", type=int, nargs=2, metavar=("LO", "HI"), default=(150, 255),
                     help="red values kept, inclusive, within 0 .. 255 (default 150 255)")
    det.add_argument("--dilate-px", type=int, default=2, help="radius of the elliptical dilation [px] (default 2)")
    det.add_argument("--min-area-px", type=float, default=20.0, help="smallest plausible ball blob [px] (default 20)")
    det.add_argument("--max-area-px", type=float, default=5000.0, help="largest plausible ball blob [px] (default 5000)")
    cal = p.add_argument_group("making a calibration")
    cal.add_argument("--calibrate", metavar="POINTS.csv", help="fit a calibration to marks: CSV with u_px,v_px,x_m,y_m")
    cal.add_argument("--out", metavar="CAL.json", help="where --calibrate writes the calibration")
    cal.add_argument("--camera-position-m", type=float, nargs=3, metavar=("X", "Y", "Z"),
                     help="camera centre [m], stored for the parallax correction")
    cal.add_argument("--camera-matrix-px", type=float, nargs=4, metavar=("FX", "FY", "CX", "CY"),
                     help="intrinsics [px]: recover the camera centre from the homography instead")
    cal.add_argument("--image-size-px", type=int, nargs=2, metavar=("W", "H"),
                     help="width and height of the images the marks were clicked in [px], stored so that an image "
                          "of another size is refused (default: the IMAGE's size when one is given)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    # imported here so that building the parser (every dmpmanifold call) does not load OpenCV
    import numpy as np

    from .._validation import plausible_float
    from ..errors import ValidationError
    from ..tasks.throw.cell.parameters import PLAUSIBLE_RANGES
    from ..tasks.throw.constants import BALL_RADIUS_M
    from ..tasks.throw.vision.calibration import Calibration
    from ..persistence import check_output_file
    from ..tasks.throw.vision.detect import MAX_DILATE_PX, check_band, detect_ball, load_image

    if args.calibrate is None and args.image is None:
        raise ValidationError("give an IMAGE, or --calibrate POINTS.csv --out CAL.json")
    for flag in ("out", "camera_position_m", "camera_matrix_px", "image_size_px"):
        if getattr(args, flag) is not None and args.calibrate is None:
            raise ValidationError(f"--{flag.replace('_', '-')} is only used with --calibrate")
    if args.calibrate is not None and args.calibration is not None:
        raise ValidationError("use either --calibrate (make a calibration) or --calibration (use one), not both")
    ball_radius = BALL_RADIUS_M
    if args.ball_radius_m is not None:
        # the cell's range for a ball's radius: 2.6 (cm) ran and put the landing 0.2 m out
        ball_radius = plausible_float(args.ball_radius_m, "--ball-radius-m", PLAUSIBLE_RANGES["ball_radius_m"])

    if args.dilate_px > MAX_DILATE_PX or args.dilate_px < 0:
        raise ValidationError(f"--dilate-px must be in 0 .. {MAX_DILATE_PX}, got {args.dilate_px}")
    # by their flags and before any work (a calibration is written only if the detection works);
    # detect-landing reads 8-bit images (load_image), so a band lies within 0 .. 255
    for flag, band in (("--green-band", args.green_band), ("--red-band", args.red_band)):
        check_band(band, flag, np.uint8)
    # by the flags, before any work: detect_ball's own message names its Python arguments
    lo_area, hi_area = args.min_area_px, args.max_area_px
    if not (math.isfinite(lo_area) and math.isfinite(hi_area) and 0 <= lo_area <= hi_area and hi_area > 0):
        raise ValidationError(f"--min-area-px and --max-area-px must be finite with 0 <= --min-area-px <= "
                              f"--max-area-px and --max-area-px > 0 [px], got {lo_area:g} and {hi_area:g}")
    calibration = None
    summary = None
    if args.calibrate is not None:
        if args.out is None:
            raise ValidationError("--calibrate needs --out CAL.json")
        check_output_file(args.out, "--out", suffixes=(".json",))
        K = None
        if args.camera_matrix_px is not None:
            fx, fy, cx, cy = args.camera_matrix_px
            K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        # fitted here, written only once everything asked of this command has worked (below)
        try:
            calibration = Calibration.from_csv(args.calibrate, camera_position_m=args.camera_position_m,
                                               camera_matrix=K, image_size_px=args.image_size_px)
        except ValidationError as exc:
            if args.image_size_px is None or "image_size_px" not in str(exc):
                raise
            raise ValidationError(f"--image-size-px must be two positive integers W H, got "
                                  f"{' '.join(map(str, args.image_size_px))}") from None
        summary = {
            "calibration": str(args.out),
            "points": len(calibration.points_px),
            "reprojection_rms_px": calibration.reprojection_rms_px,
            "floor_rms_m": calibration.floor_rms_m,
            "camera_position_m": calibration.camera_position_m,
            "image_size_px": calibration.image_size_px,
        }
        if args.image is None:
            calibration.save(args.out)
            if args.json:
                print_json(summary)
            else:
                cam = summary["camera_position_m"]
                where = (f"camera position {np.round(cam, 4).tolist()} m" if cam is not None else
                         "camera position unknown (no --camera-position-m or --camera-matrix-px given): "
                         "detect with --no-parallax")
                size = summary["image_size_px"]
                size_note = (f"images of {size[0]} x {size[1]} px" if size is not None else
                             "image size unknown (no --image-size-px given): only images smaller than the marks "
                             "are refused")
                print(f"wrote {args.out}: {summary['points']} points, reprojection RMS "
                      f"{summary['reprojection_rms_px']:.3f} px ({1000 * summary['floor_rms_m']:.2f} mm on the floor), "
                      f"{where}; {size_note}")
            return 0
    elif args.calibration is not None:
        calibration = Calibration.load(args.calibration)
    parallax = not args.no_parallax
    if calibration is not None and parallax and calibration.camera_position_m is None:
        # checked before any work (and before --out is written); the library's own message names
        # its Python argument, not the flags
        what, fix = ((f"--calibrate {args.calibrate} gives", "add --camera-position-m X Y Z or --camera-matrix-px FX FY CX CY")
                     if args.calibrate is not None else
                     (f"--calibration {args.calibration} has", "recalibrate with --camera-position-m or --camera-matrix-px"))
        raise ValidationError(
            f"{what} no camera position, needed for the ball's parallax correction: {fix}, or pass "
            f"--no-parallax (error up to ~{1000 * BALL_RADIUS_M / 3:.0f} mm per metre off the camera's nadir for a "
            "camera 3 m up)")

    image = load_image(args.image)
    if calibration is not None:
        height, width = image.shape[:2]
        if summary is not None and calibration.image_size_px is None:
            # the marks of --calibrate were clicked in images like this one
            calibration = dataclasses.replace(calibration, image_size_px=(width, height))
            summary["image_size_px"] = calibration.image_size_px
        what = (f"IMAGE {args.image}" if summary is not None else
                f"IMAGE {args.image} (--calibration {args.calibration})")
        calibration.check_image(width, height, what)
    det = detect_ball(
        image, green_band=tuple(args.green_band), red_band=tuple(args.red_band), dilate_px=args.dilate_px,
        min_area_px=args.min_area_px, max_area_px=args.max_area_px,
    )
    record: dict = {
        "image": str(args.image),
        "pixel": [det.u, det.v],
        "area_px": det.area_px,
        "bbox_px": list(det.bbox),
    }
    if calibration is not None:
        x, y = calibration.contact_point(det.pixel, ball_radius_m=ball_radius, parallax=parallax)
        record["landing"] = {
            "r_m": math.hypot(x, y),
            "alpha_deg": math.degrees(math.atan2(y, x)),
            "x_m": float(x),
            "y_m": float(y),
            "parallax_corrected": parallax,
        }
    if summary is not None:  # --calibrate with an IMAGE: the calibration is kept now that the image worked
        calibration.save(args.out)
    if args.json:
        print_json(record)
    else:
        print(f"ball at pixel (u, v) = ({det.u:.2f}, {det.v:.2f}), area {det.area_px} px")
        if "landing" in record:
            ld = record["landing"]
            note = "" if ld["parallax_corrected"] else " (no parallax correction)"
            print(f"landing: r = {ld['r_m']:.4f} m, alpha = {ld['alpha_deg']:.3f} deg "
                  f"(x = {ld['x_m']:.4f} m, y = {ld['y_m']:.4f} m){note}")
    return 0
