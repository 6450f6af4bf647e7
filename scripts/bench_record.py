"""What recording costs: the default world's run with and without the MP4 recorder.

Reports the wall time of each run, the recorder's own times (TinyRenderer's
getCameraImage; the heading arrow, numpy planner panel, Pillow caption and
legends; the pipe to ffmpeg), per frame and in total, and checks the target

    (wall_with − wall_without) ≤ 1.2 × total renderer time

Runs alternate (without, with, without, with, …) and the minimum of each is
used, to damp the noise of a shared machine. The target is printed "met" or
"NOT met" (exit 1 when missed, unless --no-verdict). A recorded run whose
trajectory differs from the plain run's is an error (exit 2): the recorder is
an observer and must not change the run. Usage:

    .venv/bin/python scripts/bench_record.py [--world worlds/default.toml] [--repeat 2] [--width 640 --height 480 --fps 10 --view auto]

The defaults are the recorder's own (VideoConfig: a 1280 × 480 frame, the camera chosen by view="auto").
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from verdict import Verdicts, add_verdict_flag

from rna_bullet.episode import run
from rna_bullet.record.plot import plot_run
from rna_bullet.record.video import VIEWS, VideoConfig, VideoRecorder
from rna_bullet.world import load_world, resolve_world_path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="worlds/default.toml")
    ap.add_argument("--planner", default="rna")
    ap.add_argument("--repeat", type=int, default=2)
    defaults = VideoConfig()
    ap.add_argument("--fps", type=float, default=defaults.fps)
    ap.add_argument("--width", type=int, default=defaults.width, help="each panel's width")
    ap.add_argument("--height", type=int, default=defaults.height)
    ap.add_argument("--view", default=defaults.view, choices=VIEWS)
    ap.add_argument("--unthreaded", action="store_true", help="write to ffmpeg from the loop's thread")
    ap.add_argument("--json", metavar="FILE", help="also write the numbers here")
    add_verdict_flag(ap)
    args = ap.parse_args(argv)
    verdicts = Verdicts(enforce=not args.no_verdict)

    world = load_world(resolve_world_path(args.world))
    config = VideoConfig(fps=args.fps, width=args.width, height=args.height, view=args.view, threaded=not args.unthreaded)
    plain, recorded = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            t0 = time.perf_counter()
            r0 = run(world, planner=args.planner, seed=0)
            plain.append((time.perf_counter() - t0, r0))
            rec = VideoRecorder(Path(tmp) / f"run{k}.mp4", world, config)
            t0 = time.perf_counter()
            r1 = run(world, planner=args.planner, seed=0, observers=[rec])
            recorded.append((time.perf_counter() - t0, r1, rec, (Path(tmp) / f"run{k}.mp4").stat().st_size))
            if r1.trajectory != r0.trajectory:
                verdicts.error(f"run {k + 1}: the recorded run's trajectory differs from the plain run's "
                               "(the recorder must only observe)")
        t0 = time.perf_counter()
        plot_run(world, recorded[0][1], Path(tmp) / "run.png")
        plot_s = time.perf_counter() - t0

    wall_without = min(w for w, _ in plain)
    best = min(recorded, key=lambda x: x[0])
    wall_with, result, rec, size = best
    st = rec.stats
    frames, rendered = st["frames"], st["rendered"]
    overhead = wall_with - wall_without
    numbers = {
        "world": world.name, "status": result.status, "sim_time": result.sim_time,
        "frame_size": list(config.frame_size), "fps": config.fps, "view": rec.view, "frames": frames, "rendered": rendered,
        "mp4_bytes": size,
        "wall_without_s": [round(w, 3) for w, _ in plain], "wall_with_s": [round(x[0], 3) for x in recorded],
        "overhead_s": round(overhead, 3),
        "render_total_s": round(st["render"], 3), "panel_total_s": round(st["panel"], 3), "encode_total_s": round(st["encode"], 3),
        "render_ms_per_frame": round(1e3 * st["render"] / max(rendered, 1), 2),
        "panel_ms_per_frame": round(1e3 * st["panel"] / max(rendered, 1), 2),
        "encode_ms_per_frame": round(1e3 * st["encode"] / max(frames, 1), 2),
        "encoder_total_s": round(st["encoder"], 3),
        "encoder_ms_per_frame": round(1e3 * st["encoder"] / max(frames, 1), 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "overhead_over_render": round(overhead / st["render"], 3) if st["render"] else None,
        "target_overhead_over_render": 1.2,
        "plot_png_s": round(plot_s, 3),
    }
    numbers["target_met"] = numbers["overhead_over_render"] is not None and numbers["overhead_over_render"] <= 1.2
    print(f"{world.name}: {result.status} after {result.sim_time:.2f} s simulated; {frames} frames "
          f"{config.frame_size[0]}x{config.frame_size[1]} at {config.fps:g} fps, camera {rec.view}, {size / 1e6:.2f} MB")
    print(f"wall without recording: {', '.join(f'{w:.2f}' for w, _ in plain)} s (min {wall_without:.2f})")
    print(f"wall with recording:    {', '.join(f'{x[0]:.2f}' for x in recorded)} s (min {wall_with:.2f})")
    print(f"renderer (getCameraImage): {st['render']:.2f} s total, {numbers['render_ms_per_frame']:.2f} ms/frame")
    print(f"panel, caption, legends:   {st['panel']:.2f} s total, {numbers['panel_ms_per_frame']:.2f} ms/frame")
    print(f"loop's wait on the encoder: {st['encode']:.2f} s total, {numbers['encode_ms_per_frame']:.2f} ms/frame")
    print(f"encoder pipe writes (send): {st['encoder']:.2f} s total, {numbers['encoder_ms_per_frame']:.2f} ms/frame "
          f"({'writer thread' if config.threaded else 'loop thread'})")
    print(f"load average (1 min) at the end: {numbers['load_average_1min']}")
    print(f"overhead {overhead:.2f} s = {numbers['overhead_over_render']}x the renderer's time")
    print(f"plot_run: {plot_s:.3f} s")
    numbers["trajectories_equal"] = not verdicts.errors
    if args.json:
        Path(args.json).write_text(json.dumps(numbers, indent=2) + "\n")
    verdicts.check("recording overhead ≤ 1.2x the renderer's own time", numbers["target_met"],
                   f"{numbers['overhead_over_render']}x")
    return verdicts.report()


if __name__ == "__main__":
    sys.exit(main())
