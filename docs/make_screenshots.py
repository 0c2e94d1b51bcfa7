"""Make the recording pictures of docs/recordings.md and the README: one recording of each kind, shot in the real rerun viewer.

    python docs/make_screenshots.py [--only reach,coverage] [--work /tmp/dep_arm_shots]

Each kind runs its ``dep-arm`` command (writing an ``.rrd`` into ``--work``), then opens it in the
rerun viewer under a virtual X display with software Vulkan and saves what a user sees on open as
``docs/recording-<kind>.png`` (1600×900; the body recording at its push, see SHOT_AT). Needs the
Debian packages ``xvfb`` and ``mesa-vulkan-drivers`` (``apt-get install -y xvfb mesa-vulkan-drivers
xdotool``; the GL renderer fails under Xvfb; xdotool parks the pointer so no hover tooltip is shot).
Also prints each recording's size and the time its command took.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent
WINDOW = (1600, 900)
#: The seed of the body recording's run (its initial joint offsets).
BODY_SEED = 13

#: kind → (dep-arm arguments, the recording it writes relative to the work folder)
KINDS = {
    "reach": (["reach", "--start", "0.6,0.3", "--target=-0.5,0.5"], "reach.rrd"),
    "reach-not-found": (["reach", "--start", "0.6,0.3", "--target=-0.2,0.7", "--tolerance", "1e-9",
                         "--steps", "3000"], "reach-not-found.rrd"),
    "circle": (["circle", "--start", "0.6,0.3", "--radius", "0.6"], "circle.rrd"),
    "reach-candidates": (["reach", "--start", "0.6,0.3", "--target=-0.5,0.5", "--record-candidates", "50"],
                         "reach-candidates.rrd"),
    "arm3": (["reach", "--urdf", str(REPO / "urdf/planar_3dof/planar_3dof.urdf"), "--start", "0.6,0.3",
              "--target=-0.5,0.5"], "arm3.rrd"),
    "coverage": (["coverage", "--start", "0.6,0.3"], "coverage/coverage.rrd"),
    "reach-robust": (["reach", "--start", "0.6,0.3", "--target=-0.5,0.5", "--robust", "16", "--perturb", "x0,noise",
                      "--sigma", "1e-3"], "reach-robust.rrd"),
}

#: The body recording's run: the paper's arm in the vertical plane, pushed once (the body experiment's push).
BODY = dict(plane="xz", kappa=2.0, seed=BODY_SEED, push=(15.0, 0, 60.0, 0.1), effort=30.0)
KINDS["body"] = (["body", "--plane", BODY["plane"], "--kappa", f"{BODY['kappa']:g}", "--seed", str(BODY["seed"]),
                  "--push", "{:g}:{}:{:g}".format(*BODY["push"][:3]), "--push-duration", f"{BODY['push'][3]:g}",
                  "--effort", f"{BODY['effort']:g}"],
                 "body.rrd")
#: Kinds shown at a later moment than the one they open at, and that moment [s of their `time` timeline]:
#: the body recording opens playing at 1× from 0 (a blueprint cannot place rerun 0.41's cursor), and
#: its picture shows the push. The viewer under --screenshot-to shoots after ~0.6–0.8 s of playback
#: (measured; more under load), so the picture is of the same run recorded again playing fast enough
#: to reach the push within ~0.35 s and then looping over SHOT_LOOP_S around SHOT_AT, where the push's
#: arrow is drawn: any later moment of the shot shows it. Tried at each speed until the arrow is on screen.
SHOT_AT = {"body": 15.3}
SHOT_LOOP_S = (-0.3, 0.15)
SHOT_SPEEDS = (45.0, 60.0, 30.0)


def shot_recording(kind: str, work: Path, speed: float) -> Path:
    """``kind``'s run recorded again, playing at ``speed`` × and looping around SHOT_AT[kind]."""
    import rerun.blueprint as rrb
    from rerun.blueprint.components import AbsoluteTimeRange

    from dep_arm.body import simulate
    from dep_arm.body.result import BodyOptions, Push
    from dep_arm.experiments.body import _params
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.recording.body import record_body

    arm = Arm.from_urdf(default_urdf_path())
    result = simulate(arm, _params(BODY["kappa"]),
                      BodyOptions(plane=BODY["plane"], seed=BODY["seed"], pushes=(Push(*BODY["push"]),),
                                  effort=BODY["effort"]))
    low, high = (SHOT_AT[kind] + d for d in SHOT_LOOP_S)
    panel = rrb.TimePanel(timeline="time", state="collapsed", play_state="playing", loop_mode="selection",
                          time_selection=AbsoluteTimeRange(min=int(low * 1e9), max=int(high * 1e9)),
                          playback_speed=speed)
    return record_body(result, work / f"{kind}-shot.rrd", arm, time_panel=panel)


def shows_push(png: Path) -> bool:
    """Whether the arm view (the left 60 %, below the title bar) holds the push's red arrow."""
    from PIL import Image

    with Image.open(png) as image:
        w, h = image.size
        view = np.asarray(image.convert("RGB").crop((0, int(0.06 * h), int(0.6 * w), int(0.68 * h))), dtype=int)
    red = (view[..., 0] > 200) & (view[..., 1] < 110) & (view[..., 2] < 110)
    return int(red.sum()) > 200


def shoot_at(kind: str, work: Path, png: Path) -> None:
    for speed in SHOT_SPEEDS:
        screenshot(shot_recording(kind, work, speed), png)
        if shows_push(png):
            return
    raise SystemExit(f"{kind}: no picture showed the push at t = {SHOT_AT[kind]} s; see {png}")


def record(kind: str, work: Path) -> tuple[Path, float]:
    """Run ``kind``'s command; return its recording and the command's wall time [s]."""
    args, rrd = KINDS[kind]
    out = work / rrd
    where = ["--out", str(out.parent)] if args[0] == "coverage" else ["--record", str(out)]
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "dep_arm_cli", *args, *where], capture_output=True, text=True)
    took = time.perf_counter() - began
    if done.returncode not in (0, 1) or not out.is_file():  # 1: searched, found nothing (still recorded)
        raise SystemExit(f"{kind}: dep-arm failed ({done.returncode}):\n{done.stdout}{done.stderr}")
    return out, took


def screenshot(rrd: Path, png: Path) -> None:
    """What the viewer shows on opening ``rrd``, saved as ``png`` at WINDOW size."""
    if shutil.which("xvfb-run") is None:
        raise SystemExit("xvfb-run not found: apt-get install -y xvfb mesa-vulkan-drivers")
    raw = png.with_suffix(".raw.png")
    viewer = [sys.executable, "-m", "rerun", str(rrd), "--renderer", "vulkan", "--screenshot-to", str(raw),
              "--window-size", f"{WINDOW[0]}x{WINDOW[1]}", "--new"]
    # Xvfb's pointer sits over the 3D view and the viewer draws a hover tooltip there: keep it parked
    # in the top-left corner (xdotool, the Debian package of that name) while the viewer starts.
    # The loop ends by itself when the display closes.
    park = "(while xdotool mousemove 1 1 2>/dev/null; do sleep 0.5; done) & " if shutil.which("xdotool") else ""
    if not park:
        print("note: xdotool not found; the screenshot may show a hover tooltip", file=sys.stderr)
    command = ["xvfb-run", "-a", "-s", f"-screen 0 {WINDOW[0]}x{WINDOW[1]}x24", "sh", "-c",
               park + 'exec "$@"', "sh", *viewer]
    for _ in range(3):  # under load Xvfb now and then is not up when the viewer connects: try again
        done = subprocess.run(command, capture_output=True, text=True, timeout=300)
        if done.returncode == 0 and raw.is_file():
            break
    if done.returncode != 0 or not raw.is_file():
        raise SystemExit(f"the viewer made no screenshot of {rrd} ({done.returncode}):\n{done.stderr[-2000:]}")
    from PIL import Image

    with Image.open(raw) as image:  # the viewer renders at 2× scale under Xvfb: store the window size
        image.convert("RGB").resize(WINDOW, Image.LANCZOS).save(png, optimize=True)
    raw.unlink()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default=",".join(KINDS), help="comma-separated kinds: " + ", ".join(KINDS))
    parser.add_argument("--work", type=Path, default=Path("/tmp/dep_arm_shots"), help="folder for the .rrd files")
    parser.add_argument("--out", type=Path, default=DOCS, help="folder for recording-<kind>.png")
    options = parser.parse_args()
    kinds = [k for k in options.only.split(",") if k]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise SystemExit(f"unknown kind(s) {', '.join(unknown)}; choose from {', '.join(KINDS)}")
    options.work.mkdir(parents=True, exist_ok=True)
    options.out.mkdir(parents=True, exist_ok=True)
    for kind in kinds:
        rrd, took = record(kind, options.work)
        png = options.out / f"recording-{kind}.png"
        if kind in SHOT_AT:
            shoot_at(kind, options.work, png)
        else:
            screenshot(rrd, png)
        print(f"{kind}: {rrd} {rrd.stat().st_size / 1e6:.2f} MB, command {took:.1f} s -> {png}")


if __name__ == "__main__":
    main()
