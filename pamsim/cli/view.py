"""``pamsim view``: open saved rerun recordings (or draw them without a display)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..checks import output_file
from ..errors import ConfigError
from ..recording.files import plot_recording
from ..recording.viewer import open_viewer, recording_files, screenshot, viewer_command
from .common import finite_float, need_display

__all__ = ["register", "run"]


def run(args: argparse.Namespace) -> int:
    files = recording_files(args.files)
    if args.png is not None or args.screenshot is not None:
        for flag, path in (("--png", args.png), ("--screenshot", args.screenshot)):
            if path is not None:
                output_file(path, flag, suffixes=(".png",))
        if len(files) != 1:
            raise ConfigError(f"--png and --screenshot take one recording, got {len(files)}")
        if args.png is not None:
            print(plot_recording(files[0], args.png))
        if args.screenshot is not None:
            print(screenshot(files[0], args.screenshot, at_s=args.at))
        return 0
    cmd = viewer_command(files)
    if args.print_command:
        print(" ".join(cmd))
        return 0
    need_display("pamsim view", "draw the recording with --png FILE.png instead")
    return open_viewer(cmd)


def register(sub) -> None:
    p = sub.add_parser("view", help="open the rerun viewer on saved recordings",
                       description="Open the rerun viewer on saved .rrd recordings (files, or "
                                   "folders of them as written by `reproduce --rerun DIR`). "
                                   "Opening a file needs no network; to keep rerun's usage "
                                   "analytics off run `rerun analytics disable` once "
                                   "(docs/recording.md).")
    p.add_argument("files", nargs="+", metavar="FILE.rrd", type=Path)
    p.add_argument("--print-command", action="store_true",
                   help="print the viewer command instead of running it")
    p.add_argument("--png", type=Path, metavar="FILE.png",
                   help="render the recording's time series to FILE.png (no viewer, "
                        "no display needed) instead of opening the viewer")
    p.add_argument("--screenshot", type=Path, metavar="FILE.png",
                   help="save a screenshot of rerun's headless viewer (needs a Vulkan "
                        "adapter, e.g. Mesa's software one) instead of opening a window")
    p.add_argument("--at", type=finite_float, metavar="SECONDS",
                   help="time shown by --screenshot [s] (default: the end of the run)")
    p.set_defaults(func=run)
