"""Command line `cdpr-workspace`: volume, distance, contains (and the bag tools)."""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from ..core.errors import CdprError
from ..core.model import DEFAULT_PLANAR_RAYS, DEFAULT_SUBDIVISIONS, check_position
from ..core.robot import load_robot
from ..core.rotation import quaternion_to_matrix, rpy_to_matrix
from ..core.volume_full import DEFAULT_LINES, DEFAULT_LINES_PLANAR, star_fraction
from ..core.workspaces import KINDS, build_workspace_model, full_volume_of, signed_distance_of
from . import bags


def _add_workspace(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workspace", choices=sorted(KINDS), default="closure",
                        help="wrench closure (default) or wrench feasibility (needs `forces` in the robot file)")


def _add_robot(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", required=True, help="robot YAML file (see config/)")
    _add_workspace(parser)
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--rpy", nargs=3, type=float, metavar=("R", "P", "Y"),
                       help="orientation: roll, pitch, yaw in radians about fixed x, y, z (default identity)")
    group.add_argument("--quaternion", nargs=4, type=float, metavar=("X", "Y", "Z", "W"),
                       help="orientation as a quaternion (normalised)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdpr-workspace",
                                     description="Wrench-closure and wrench-feasible translational workspace of cable robots.")
    sub = parser.add_subparsers(dest="command", required=True)
    vol = sub.add_parser("volume", help="hull, volume and surface at one orientation")
    _add_robot(vol)
    vol.add_argument("--center", nargs="+", type=float, help="hull centre (m); automatic by default")
    vol.add_argument("--subdivisions", type=int, default=DEFAULT_SUBDIVISIONS,
                     help=f"octahedron subdivisions (default {DEFAULT_SUBDIVISIONS})")
    vol.add_argument("--rays", type=int, default=DEFAULT_PLANAR_RAYS,
                     help=f"rays of a planar boundary (default {DEFAULT_PLANAR_RAYS})")
    vol.add_argument("--lines", type=int, default=None,
                     help="lines of the whole-workspace measure (default "
                          f"{DEFAULT_LINES} spatial, {DEFAULT_LINES_PLANAR} planar)")
    for name, text in (("distance", "signed distance to the workspace boundary"),
                       ("contains", "is the position wrench-closure")):
        p = sub.add_parser(name, help=text)
        _add_robot(p)
        where = p.add_mutually_exclusive_group(required=True)
        where.add_argument("--position", nargs="+", type=float, help="platform position (m)")
        where.add_argument("--positions", metavar="FILE.csv",
                           help="one position a line, comma-separated, no header; answers are lists in file order")
    ren = sub.add_parser("render", help="PNG picture of the workspace (several --rpy: side by side)")
    ren.add_argument("--robot", required=True, help="robot YAML file")
    _add_workspace(ren)
    ren.add_argument("--rpy", nargs=3, type=float, action="append", metavar=("R", "P", "Y"),
                     help="orientation in radians; repeat for panels side by side (default identity)")
    ren.add_argument("--subdivisions", type=int, default=DEFAULT_SUBDIVISIONS, help="hull subdivisions")
    ren.add_argument("--out", required=True, help="output PNG")
    ren.add_argument("--json", action="store_true", help="print one JSON object")
    exp = sub.add_parser("export", help="hull as a watertight STL, PLY or OBJ mesh")
    _add_robot(exp)
    exp.add_argument("--format", required=True, choices=["stl", "ply", "obj"], help="mesh format")
    exp.add_argument("--subdivisions", type=int, default=DEFAULT_SUBDIVISIONS, help="hull subdivisions")
    exp.add_argument("--out", required=True, help="output file")
    swp = sub.add_parser("sweep", help="volume over a grid of orientations and their intersection")
    swp.add_argument("--robot", required=True, help="robot YAML file")
    _add_workspace(swp)
    for axis in ("roll", "pitch", "yaw"):
        swp.add_argument(f"--{axis}-deg", nargs=2, type=float, default=[0.0, 0.0], metavar=("FROM", "TO"),
                         help=f"{axis} range in degrees (default 0 0)")
    swp.add_argument("--steps", type=int, default=7, help="values per swept axis (default 7)")
    swp.add_argument("--subdivisions", type=int, default=3, help="hull subdivisions (default 3)")
    swp.add_argument("--plot", help="write a PNG plot of volume against yaw")
    swp.add_argument("--csv", help="write the table as CSV")
    swp.add_argument("--json", action="store_true", help="print one JSON object")
    bags.add_commands(sub)  # the bag tools register their own sub-commands
    return parser


def orientation_from(args) -> np.ndarray:
    """3 x 3 rotation from --rpy / --quaternion (identity by default)."""
    if getattr(args, "quaternion", None):
        return quaternion_to_matrix(*args.quaternion)
    if getattr(args, "rpy", None):
        return rpy_to_matrix(*args.rpy)
    return np.eye(3)


def _finite(value: float):
    return value if math.isfinite(value) else None


def run(args) -> dict:
    """Execute one parsed command; returns the JSON-able result."""
    if args.command in ("replay", "play", "demo"):
        return bags.run(args)
    robot = load_robot(args.robot)
    kind = args.workspace
    if args.command == "render":
        from .render import render

        rpys = args.rpy or [[0.0, 0.0, 0.0]]
        panels = [(build_workspace_model(kind, robot, rpy_to_matrix(*r), subdivisions=args.subdivisions),
                   f"{kind} rpy ({r[0]:.3g}, {r[1]:.3g}, {r[2]:.3g}) rad") for r in rpys]
        out = render(panels, args.out)
        out["volumes"] = [m.hull.volume for m, _ in panels]
        out["workspace"] = kind
        return out
    if args.command == "sweep":
        from .sweep import orientation_grid, plot_sweep, sweep

        grid = orientation_grid(args.roll_deg, args.pitch_deg, args.yaw_deg, args.steps)
        result = sweep(robot, grid, subdivisions=args.subdivisions, workspace=kind)
        if args.plot:
            plot_sweep(result, args.plot)
        if args.csv:
            with open(args.csv, "w", encoding="utf-8") as fh:
                fh.write("roll_rad,pitch_rad,yaw_rad,volume,volume_polyhedron,center_inside\n")
                for r in result["rows"]:
                    fh.write(f"{r['roll']},{r['pitch']},{r['yaw']},{r['volume']},{r['volume_polyhedron']},"
                             f"{r['center_inside']}\n")
        if not args.json:
            print(f"{'roll':>8} {'pitch':>8} {'yaw':>8}  volume")
            for r in result["rows"]:
                print(f"{np.degrees(r['roll']):8.2f} {np.degrees(r['pitch']):8.2f} {np.degrees(r['yaw']):8.2f}"
                      f"  {r['volume']:.5g}")
            print(f"intersection over the set: {result['intersection_volume']:.5g} "
                  f"({result['intersection_message']})")
            return None
        return result
    rotation = orientation_from(args)
    if args.command == "export":
        from .export import write_mesh

        out = write_mesh(build_workspace_model(kind, robot, rotation, subdivisions=args.subdivisions), args.out,
                         args.format)
        out["workspace"] = kind
        return out
    if args.command == "volume":
        return _volume(robot, rotation, args, kind)
    if args.positions:
        positions = read_positions(args.positions, robot)  # before any work: a bad line fails fast
        model = build_workspace_model(kind, robot, rotation)
        if args.command == "contains":
            return {"robot": robot.name, "workspace": kind, "inside": [bool(v) for v in model.contains(positions)]}
        results = [signed_distance_of(model, p) for p in positions]
        return {"robot": robot.name, "workspace": kind, "distance": [_finite(r.distance) for r in results],
                "distance_upper": [_finite(r.distance_upper) for r in results], "inside": [r.inside for r in results],
                "nearest": [r.nearest.tolist() for r in results], "model_valid": model.valid}
    position = check_position(robot, args.position)  # before any work: a bad position fails fast
    model = build_workspace_model(kind, robot, rotation)
    if args.command == "contains":
        out = {"robot": robot.name, "workspace": kind, "position": position.tolist()}
        if kind == "feasible":
            margin, inside = model.margins(position)
            out.update(inside=bool(inside[0]), capacity_margin=float(margin[0]), capacity_margin_unit="N",
                       capacity_margin_scaling=f"moments divided by rho = {model.moment_scale:.6g} m "
                                               "(the largest platform-point radius)")
        else:
            out["inside"] = bool(model.contains(position)[0])
        return out
    result = signed_distance_of(model, position)
    return {"robot": robot.name, "workspace": kind, "position": position.tolist(),
            "distance": _finite(result.distance), "distance_upper": _finite(result.distance_upper),
            "inside": result.inside, "nearest": result.nearest.tolist(), "direction": result.direction.tolist(),
            "boundary_found": result.found, "model_valid": model.valid}


def _volume(robot, rotation, args, kind: str) -> dict:
    """Hull volume, whole-workspace volume and what each is worth."""
    model = build_workspace_model(kind, robot, rotation, center=args.center, subdivisions=args.subdivisions,
                                  planar_rays=args.rays)
    hull = model.hull
    notes = list(robot.notes)
    if not hull.volume_converged:
        notes.append("volume: " + hull.volume_note)
    full = full_volume_of(model, args.lines)
    whole = {"volume_full": full.volume, "volume_full_error": full.error,
             "star_fraction": star_fraction(hull.volume, full), "volume_full_message": full.message}
    if not full.converged:
        notes.append("volume_full: " + full.message)
    return {
        "robot": robot.name, "workspace": kind, "motion_pattern": robot.pattern.value,
        "motion_pattern_inferred": robot.pattern_inferred,
        "volume": hull.volume, "volume_polyhedron": hull.volume_polyhedron, "surface": hull.surface, **whole,
        "center": hull.center.tolist(), "center_inside": hull.center_inside, "bounded": hull.bounded,
        "vertices": int(hull.vertices.shape[0]),
        "triangles": int(hull.triangles.shape[0]) if not hull.planar else 0,
        "message": hull.message, "notes": notes,
    }


def read_positions(path: str, robot) -> np.ndarray:
    """Positions (n x dim, metres) from a CSV file: one position a line, comma-separated, no header.

    Blank lines are skipped; a line that is not `dim` finite numbers is an error naming its number.
    """
    rows = []
    with open(path, encoding="utf-8") as fh:
        for number, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                values = [float(v) for v in line.split(",")]
                rows.append(check_position(robot, values))
            except (ValueError, CdprError) as exc:
                raise CdprError(f"{path}, line {number}: {exc}; each line needs {robot.dim} comma-separated "
                                "numbers (metres), no header") from None
    if not rows:
        raise CdprError(f"{path} holds no positions: write one position a line, comma-separated")
    return np.array(rows)


def _print_text(out: dict) -> None:
    for key, value in out.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        elif isinstance(value, list) and value and isinstance(value[0], float):
            value = "[" + ", ".join(f"{v:.6g}" for v in value) + "]"
        print(f"{key}: {value}")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        out = run(args)
    except CdprError as exc:
        print(f"cdpr-workspace: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"cdpr-workspace: error: {exc}", file=sys.stderr)
        return 2
    if out is None:
        return 0
    if getattr(args, "json", False):
        print(json.dumps(out))
    else:
        _print_text(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
