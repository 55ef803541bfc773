"""Play an exported policy in native MuJoCo (CPU, the C engine) at 50 Hz with the training PD law.

    python -m experiments.play POLICY_DIR [--gait trot] [--command VX VY WZ] [--seconds 10]
                               [--video out.gif|out.mp4] [--headless]

* With a display (``$DISPLAY``) and no ``--video``/``--headless``: MuJoCo's interactive viewer, in real
  time. Keys: Up/Down vx -+0.25 m/s, Left/Right vy +-0.25 m/s, PageUp/PageDown wz +-0.25 rad/s,
  Home next gait, End zero command (the current command and gait are printed on every change).
* ``--video``: headless rendering (``MUJOCO_GL=egl`` unless set) with a camera tracking the base; a
  ``.gif`` is written with Pillow, an ``.mp4`` with ``ffmpeg`` when it is installed.
* Otherwise (no display): the loop runs headless and prints the measured control-loop rate and the
  mean base-frame velocity, so ``make demo`` works on a machine without a screen.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from experiments import cli
from omnimimic_jax.core.errors import InputError

FPS = 25  # video frames per second (every second control step)
KEY_UP, KEY_DOWN, KEY_LEFT, KEY_RIGHT = 265, 264, 263, 262
KEY_PAGE_UP, KEY_PAGE_DOWN, KEY_HOME, KEY_END = 266, 267, 268, 269
STEP = 0.25  # command change per key press


def _parse(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "policy_dir", type=Path, help="export directory (policy.json + policy.npz) or a run directory"
    )
    parser.add_argument("--gait", default="trot", help="gait to play")
    parser.add_argument(
        "--command",
        type=float,
        nargs=3,
        default=[1.0, 0.0, 0.0],
        metavar=("VX", "VY", "WZ"),
        help="command (vx m/s, vy m/s, wz rad/s), within the export's command.max_abs",
    )
    parser.add_argument(
        "--reference-lead",
        type=float,
        default=1.0,
        choices=(1.0, -1.0),
        help="s_r for a policy that sees the reference lead: 1 the clip's own lead, -1 its mirror image's",
    )
    parser.add_argument("--seconds", type=float, default=10.0, help="duration of a headless run or a video")
    parser.add_argument(
        "--video", type=Path, help="record a .gif (Pillow) or .mp4 (ffmpeg) here instead of a viewer"
    )
    parser.add_argument(
        "--headless",
        action="store_true",
        help="no viewer: run the loop and print rate and mean velocity (exit 1 on a fall)",
    )
    return parser.parse_args(argv)


VIDEO_SUFFIXES = (".gif", ".mp4")


def check_arguments(args, policy) -> None:
    """Refuse, before anything runs, what would fail (or silently mislead) later: a gait the policy does
    not know, a non-finite or out-of-range command (the export's own bounds), a mirrored reference lead
    for a policy that does not see one, a duration that is not a positive number of control steps, and a
    video path that cannot be written."""
    policy.gait_one_hot(args.gait)
    bounds = policy.description["command"]["max_abs"]
    for axis, value, bound in zip(("vx", "vy", "wz"), args.command, bounds, strict=True):
        if not math.isfinite(value) or abs(value) > bound:
            raise InputError(
                f"--command: {axis} = {value} is outside this policy's command range [-{bound}, {bound}] "
                f"({args.policy_dir}/policy.json, command.max_abs)"
            )
    if args.reference_lead != 1.0 and not policy.sees_lead:
        raise InputError(
            f"--reference-lead {args.reference_lead}: {args.policy_dir}/policy.json has no 'reference_lead' "
            "term (observation.terms); its clips play as recorded"
        )
    if not math.isfinite(args.seconds) or args.seconds < policy.control_dt:
        raise InputError(
            f"--seconds {args.seconds}: expected a duration of at least one control step "
            f"({policy.control_dt} s)"
        )
    if args.video is not None:
        video = args.video
        if video.suffix not in VIDEO_SUFFIXES:
            raise InputError(f"--video {video}: expected a {' or '.join(VIDEO_SUFFIXES)} path")
        if not video.parent.is_dir():
            raise InputError(f"--video {video}: the directory {video.parent} does not exist")
        if video.suffix == ".mp4" and shutil.which("ffmpeg") is None:
            raise InputError(f"--video {video}: writing .mp4 needs ffmpeg on PATH; use a .gif path instead")


def run_headless(sim, command, gait, steps: int) -> dict:
    import numpy as np

    velocities = []
    fell_at = None
    t0 = time.perf_counter()
    for t in range(steps):
        sim.control_step(command, gait)
        velocities.append(sim.base_velocity())
        if sim.fallen():
            fell_at = t * sim.policy.control_dt
            print(f"fell at {fell_at:.2f} s")
            break
    elapsed = time.perf_counter() - t0
    rate = len(velocities) / elapsed
    window = np.array(velocities[min(50, len(velocities) - 1) :])
    return {
        "control_hz": rate,
        "realtime_factor": rate * sim.policy.control_dt,
        "mean_velocity": window.mean(0),
        "fell_at": fell_at,
    }


def record_video(sim, command, gait, steps: int, path: Path) -> None:
    import mujoco
    from PIL import Image

    renderer = mujoco.Renderer(sim.model, 360, 480)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = sim.model.body("base").id
    camera.distance, camera.elevation, camera.azimuth = 1.6, -20.0, 135.0
    frames = []
    per_frame = max(1, round(1.0 / (FPS * sim.policy.control_dt)))
    for t in range(steps):
        sim.control_step(command, gait)
        if t % per_frame == 0:
            renderer.update_scene(sim.data, camera)
            frames.append(Image.fromarray(renderer.render()))
    renderer.close()
    if path.suffix == ".gif":
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=1000 // FPS, loop=0)
    elif path.suffix == ".mp4":  # check_arguments made sure ffmpeg is there
        with tempfile.TemporaryDirectory() as tmp:
            for i, frame in enumerate(frames):
                frame.save(f"{tmp}/{i:05d}.png")
            cmd = ["ffmpeg", "-y", "-loglevel", "error", "-framerate", str(FPS), "-i", f"{tmp}/%05d.png"]
            subprocess.run([*cmd, "-pix_fmt", "yuv420p", str(path)], check=True)
    else:
        raise SystemExit(f"{path}: expected a .gif or .mp4 video path")
    print(f"wrote {path} ({len(frames)} frames at {FPS} fps)")


def run_viewer(sim, command, gait) -> None:
    import mujoco.viewer

    state = {"command": list(command), "gait": gait}
    changes = {
        KEY_UP: (0, STEP),
        KEY_DOWN: (0, -STEP),
        KEY_LEFT: (1, STEP),
        KEY_RIGHT: (1, -STEP),
        KEY_PAGE_UP: (2, STEP),
        KEY_PAGE_DOWN: (2, -STEP),
    }
    gaits = sim.policy.gaits

    def on_key(key):
        if key in changes:
            axis, delta = changes[key]
            state["command"][axis] = round(state["command"][axis] + delta, 3)
        elif key == KEY_HOME:
            state["gait"] = gaits[(gaits.index(state["gait"]) + 1) % len(gaits)]
        elif key == KEY_END:
            state["command"] = [0.0, 0.0, 0.0]
        else:
            return
        print(f"gait {state['gait']}, command {state['command']}", flush=True)

    with mujoco.viewer.launch_passive(sim.model, sim.data, key_callback=on_key) as viewer:
        while viewer.is_running():
            start = time.perf_counter()
            sim.control_step(state["command"], state["gait"])
            if sim.fallen():
                sim.reset()
            viewer.sync()
            time.sleep(max(0.0, sim.policy.control_dt - (time.perf_counter() - start)))


def main(argv: list[str] | None = None) -> dict | None:
    args = _parse(argv)
    headless = args.headless or args.video is not None or not os.environ.get("DISPLAY")
    if args.video is not None:
        os.environ.setdefault("MUJOCO_GL", "egl")
    from omnimimic_jax.policy.deploy import NumpyPolicy
    from omnimimic_jax.policy.export_format import export_dir
    from omnimimic_jax.policy.native import NativeSim

    policy = NumpyPolicy.load(export_dir(args.policy_dir))  # a run directory's policy/, or the export
    check_arguments(args, policy)
    sim = NativeSim(policy, reference_lead=args.reference_lead)
    steps = round(args.seconds / policy.control_dt)
    iteration = policy.description["iteration"]
    print(f"{args.policy_dir} (iteration {iteration}): {args.gait}, command {args.command}")
    if args.video is not None:
        record_video(sim, args.command, args.gait, steps, args.video)
        return None
    if not headless:
        run_viewer(sim, args.command, args.gait)
        return None
    result = run_headless(sim, args.command, args.gait, steps)
    v = result["mean_velocity"]
    print(
        f"headless (no display): control loop {result['control_hz']:,.0f} Hz "
        f"({result['realtime_factor']:.1f}x real time); mean base-frame velocity after 1 s: "
        f"vx {v[0]:+.2f} m/s, vy {v[1]:+.2f} m/s, wz {v[2]:+.2f} rad/s"
    )
    if result["fell_at"] is not None:  # a headless run is a check: a fall is its failure
        raise SystemExit(f"the robot fell at {result['fell_at']:.2f} s ({args.gait}, command {args.command})")
    return result


if __name__ == "__main__":
    cli.run(main)
