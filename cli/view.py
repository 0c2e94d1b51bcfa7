"""``dep-arm view``: open a recording in the rerun viewer (a window, or the browser viewer)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Annotated

import typer

from dep_arm_cli.guard import fail


def view(
    file: Annotated[Path, typer.Argument(help="A .rrd recording.", show_default=False)],
    web: Annotated[bool, typer.Option("--web", help="Serve the browser viewer on 127.0.0.1 instead of opening "
                                                    "a window.")] = False,
) -> None:
    """Open a recording in the rerun viewer."""
    from dep_arm.recording import check_recording

    check_recording(file)
    command = [sys.executable, "-m", "rerun"]
    if web:
        command += ["--web-viewer", "--bind", "127.0.0.1", str(file)]
    else:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
            raise fail(f"no display to open a viewer window on. Serve it to a browser with "
                        f"`dep-arm view {file} --web`, or copy the file to a machine with a display and "
                        f"run `rerun {file}` (rerun-sdk {_rerun_version()}).")
        command.append(str(file))
    # Its own process group, so that stopping dep-arm stops the viewer and its web server with it.
    viewer = subprocess.Popen(command, start_new_session=True)
    try:
        code = viewer.wait()
    except BaseException:  # Ctrl-C, SIGTERM: take the viewer down too, then report the signal
        _stop_process_group(viewer)
        raise
    raise typer.Exit(code)


def _stop_process_group(process: subprocess.Popen, grace_s: float = 3.0) -> None:
    import signal

    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(process.pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        try:
            process.wait(grace_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _rerun_version() -> str:
    from importlib.metadata import version

    return version("rerun-sdk")
