"""``gat-sim view FILE.rrd``: open a recorded rollout in the Rerun viewer.

Headless (no ``DISPLAY`` or ``WAYLAND_DISPLAY``), it verifies the file and prints how to watch it
on a machine with a screen instead of failing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from gat_sim.errors import InvalidArgumentError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a .rrd recording (from demo or rollout)")


def _rerun_executable() -> str:
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise InvalidArgumentError("the 'rerun' viewer is not installed (pip install rerun-sdk)")
    return found


def run(args: argparse.Namespace) -> int:
    path: Path = args.file
    if not path.is_file():
        raise InvalidArgumentError(f"no such recording: {path}")
    if path.suffix != ".rrd":
        raise InvalidArgumentError(f"expected a .rrd file, got {path.name!r}")
    rerun = _rerun_executable()
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        check = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True)
        if check.returncode != 0:
            print(check.stderr, file=sys.stderr)
            return 1
        print(f"{path}: a valid Rerun recording ({path.stat().st_size / 1e6:.1f} MB).")
        print("No display here. To watch it, copy it to a machine with a screen and run:")
        print(f"    rerun {path.name}        (pip install rerun-sdk)")
        print("or serve it to a browser from here with:")
        print(f"    {rerun} --web-viewer {path}")
        return 0
    return subprocess.call([rerun, str(path)])
