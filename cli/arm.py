"""The arm commands: ``dep-arm arm`` (what an arm is) and ``dep-arm urdf planar`` (write one)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm_cli.common import EeFrame, Json, Robot, Urdf, load_arm, parse_floats
from dep_arm_cli.guard import GuardedGroup, strict_json


def arm(
    urdf: Urdf = None,
    ee_frame: EeFrame = None,
    robot: Robot = None,
    as_json: Json = False,
) -> None:
    """Show an arm's joints, limits, frames and workspace extent."""
    info = load_arm(urdf, ee_frame, robot).describe()
    if as_json:
        typer.echo(strict_json(info))
        return
    typer.echo(f"URDF: {info['urdf']}")
    typer.echo(f"end-effector frame: {info['ee_frame']}")
    typer.echo("actuated joints:")
    for joint in info["joints"]:
        typer.echo(f"  {joint['name']:<16} {joint['type']:<11} axis {joint['axis']}  "
                   f"limits [{joint['lower']:+.4f}, {joint['upper']:+.4f}] rad")
    low, high = info["reach_range"]
    typer.echo(f"reach: {low:.3f} to {high:.3f} m from the first joint")
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    typer.echo(f"workspace box: x [{lo[0]:.3f}, {hi[0]:.3f}]  y [{lo[1]:.3f}, {hi[1]:.3f}]  "
               f"z [{lo[2]:.3f}, {hi[2]:.3f}] m")
    if info.get("plane"):
        typer.echo(f"planar: normal {info['plane']['normal']} through {info['plane']['point']}")
    typer.echo(f"frames: {', '.join(info['frames'])}")


urdf_app = typer.Typer(help="Write arm URDF files.", no_args_is_help=True, cls=GuardedGroup)


@urdf_app.command("planar")
def urdf_planar(
    links: Annotated[str, typer.Option("--links", help="Segment lengths L1,L2,...,Ln [m], each > 0.",
                                       show_default=False)],
    out: Annotated[Path, typer.Option("--out",
                                      help="URDF file to write (folders are created; an existing file is replaced).",
                                      show_default=False)],
    plane: Annotated[str, typer.Option(help="Plane of motion: xy (joints about +z) or xz (joints about -y).")] = "xy",
    base_offset: Annotated[str, typer.Option("--base-offset",
                                             help="World position X,Y,Z of the first joint [m].")] = "0,0,0",
    name: Annotated[Optional[str], typer.Option(help="Robot name (default: planar_<n>dof, planar_<n>dof_xz).",
                                                show_default=False)] = None,
) -> None:
    """Write an n-link planar arm (revolute joints, limits ±π, ee frame ee_link at the tip) and check it loads."""
    from dep_arm.kinematics.generate import write_planar_arm

    lengths = parse_floats("--links", links, example="0.4,0.35,0.25 [m]")
    offset = parse_floats("--base-offset", base_offset, count=3, example="0,0,0.5 [m]")
    path = write_planar_arm(list(lengths), out, plane=plane, name=name, base_offset=offset)
    axis = "+z" if plane == "xy" else "-y"
    typer.echo(f"wrote {path}: {len(lengths)} revolute joints about {axis} (limits ±π rad), segments "
               f"{', '.join(f'{v:g}' for v in lengths)} m (reach {sum(lengths):g} m), first joint at "
               f"({', '.join(f'{v:g}' for v in offset)}) m, end-effector frame ee_link; loads in Pinocchio and rerun")
    typer.echo(f"  use it: dep-arm arm --urdf {path}")
