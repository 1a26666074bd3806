"""``gat-sim view FILE.rrd [--screenshot DIR [--times T ...]]``: look at a recorded rollout.

Without ``--screenshot``: on a machine with a display (``DISPLAY`` or ``WAYLAND_DISPLAY``) it
opens the Rerun viewer; headless, it verifies the file and prints how to watch it elsewhere.

With ``--screenshot DIR``: it starts the real Rerun viewer headless (on Mesa's software Vulkan,
lavapipe: ``apt-get install -y --no-install-recommends mesa-vulkan-drivers libvulkan1``), opens
the recording with the layout sent in it, and for each time ``T`` [s] on ``sim_time`` writes
``DIR/shot_t<T>.png`` (``DIR`` is made if missing; a file standing there is refused before the
viewer starts). It prints every view with what it reported, and exits 1 when a view
reported an error or a screenshot is a single flat colour (nothing drawn). The default times are
5 %, 50 % and 95 % of the recording's ``sim_time`` span. The viewer's OpenGL path does not work on
Mesa's software renderer ("R32Float unsupported"); its Vulkan path does.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from experiments.results import output_dir
from gat_sim.errors import GatSimError, InvalidArgumentError
from gat_sim.recording_layout import SIM_TIMELINE

__all__ = ["LAVAPIPE_ICD", "Screenshots", "ViewerUnavailableError", "screenshots"]

#: Mesa's software Vulkan driver (Debian/Ubuntu package mesa-vulkan-drivers).
LAVAPIPE_ICD = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
#: Default screenshot times as fractions of the recording's sim_time span.
DEFAULT_TIME_FRACTIONS = (0.05, 0.5, 0.95)
_START_TIMEOUT_S = 30.0
_LOAD_TIMEOUT_S = 180.0
_SIZE = "1600x1000"  # the viewer's window for screenshots, WIDTHxHEIGHT [px]
_SETTLE_S = 2.0  # let the viewer draw the new time before the screenshot
_FLAT_SIZE = (64, 40)  # a screenshot shrunk to this many pixels with <= 2 colours is flat


class ViewerUnavailableError(GatSimError):
    """The Rerun viewer cannot run here (no viewer binary, no software Vulkan)."""


@dataclass
class Screenshots:
    """What a headless viewer session showed.

    Attributes:
        files: The PNGs written, one per time.
        views: ``(view class, name, reports)`` per view of the layout.
        errors: Views' error reports and viewer ERROR log lines.
        flat: Screenshots that are a single flat colour.
    """

    files: list[Path] = field(default_factory=list)
    views: list[tuple[str, str, list[str]]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    flat: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors and not self.flat


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="a .rrd recording (from demo or rollout)")
    parser.add_argument(
        "--screenshot",
        type=Path,
        default=None,
        metavar="DIR",
        help="headless: write screenshots of the real viewer to DIR (needs lavapipe)",
    )
    parser.add_argument(
        "--times",
        type=float,
        nargs="+",
        default=None,
        metavar="T",
        help="sim_time of each screenshot [s] (default: 5 %%, 50 %%, 95 %% of the recording)",
    )
    parser.add_argument(
        "--size", default=_SIZE, help="viewer window size WIDTHxHEIGHT [px] of the screenshots"
    )


def _rerun_executable() -> str:
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerUnavailableError("the 'rerun' viewer is not installed (pip install rerun-sdk)")
    return found


def _check_file(path: Path) -> None:
    """A readable Rerun recording at ``path``, or a typed error that says what it is instead.

    The SDK's reader opens it and reads its first chunk: ``rerun rrd verify`` passes a file that
    is not a recording at all ("0 files verified without error")."""
    if path.is_dir():
        raise InvalidArgumentError(
            f"{path} is a folder; give its .rrd file (e.g. {path}/rollout.rrd)"
        )
    if not path.is_file():
        raise InvalidArgumentError(f"no such recording: {path}")
    if path.suffix != ".rrd":
        raise InvalidArgumentError(f"expected a .rrd file, got {path.name!r}")
    from rerun.chunk import RrdReader

    try:
        next(iter(RrdReader(path).stream()), None)
    except (RuntimeError, OSError, ValueError) as err:
        raise InvalidArgumentError(f"{path} is not a Rerun recording: {err}") from None


def sim_time_span_s(path: Path) -> tuple[float, float]:
    """First and last ``sim_time`` [s] in a recording (0, 0 without any)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    lo, hi = float("inf"), float("-inf")
    for chunk in RrdReader(path).stream():
        if SIM_TIMELINE in chunk.timeline_names:
            ns = chunk.to_record_batch().column(SIM_TIMELINE).cast(pa.int64()).to_numpy()
            if len(ns):
                lo, hi = min(lo, float(ns.min()) / 1e9), max(hi, float(ns.max()) / 1e9)
    return (0.0, 0.0) if lo > hi else (lo, hi)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _is_flat(png: Path) -> bool:
    import numpy as np
    from PIL import Image

    with Image.open(png) as im:
        small = np.asarray(im.convert("RGB").resize(_FLAT_SIZE)).reshape(-1, 3)
        return len(np.unique(small, axis=0)) <= 2


@contextlib.contextmanager
def _viewer_environment() -> Iterator[None]:
    """Vulkan on lavapipe and a private XDG runtime folder for the spawned viewer, restored
    afterwards."""
    saved = {k: os.environ.get(k) for k in ("VK_ICD_FILENAMES", "XDG_RUNTIME_DIR")}
    with tempfile.TemporaryDirectory(prefix="gat-sim-xdg-") as xdg:
        os.chmod(xdg, 0o700)
        os.environ["VK_ICD_FILENAMES"] = str(LAVAPIPE_ICD)
        os.environ.setdefault("XDG_RUNTIME_DIR", xdg)
        try:
            yield
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def screenshots(
    path: Path, out: Path, times_s: Sequence[float], *, size: str = "1600x1000"
) -> Screenshots:
    """Screenshots of a recording in the real Rerun viewer, headless (see the module docstring).

    Raises:
        ViewerUnavailableError: no lavapipe, no viewer binary, or the viewer did not start.
    """
    import rerun as rr

    if not LAVAPIPE_ICD.is_file():
        raise ViewerUnavailableError(
            f"no software Vulkan driver at {LAVAPIPE_ICD}: apt-get install -y "
            "--no-install-recommends mesa-vulkan-drivers libvulkan1"
        )
    executable = _rerun_executable()
    output_dir(out)  # before the viewer starts: a folder that cannot be made is one line
    result = Screenshots()
    with _viewer_environment():
        viewer = rr.Viewer.spawn(
            headless=True,
            port=_free_port(),
            hide_welcome_screen=True,
            executable_path=executable,
            extra_args=["--renderer", "vulkan", "--window-size", size],
        )
        try:
            deadline = time.monotonic() + _START_TIMEOUT_S
            while True:
                try:
                    viewer.get_state()
                    break
                except Exception as err:  # the viewer is still starting: it answers nothing
                    if time.monotonic() > deadline:
                        raise ViewerUnavailableError(f"the viewer did not start: {err}") from None
                    time.sleep(0.5)
            viewer.open(str(path.resolve()))
            deadline = time.monotonic() + _LOAD_TIMEOUT_S
            while viewer.get_state().loading and time.monotonic() < deadline:
                time.sleep(0.5)
            for t in times_s:
                viewer.set_time(SIM_TIMELINE, duration=float(t), play_state="paused")
                time.sleep(_SETTLE_S)
                png = out / f"shot_t{round(t):04d}.png"
                viewer.save_screenshot(str(png))
                result.files.append(png)
                if _is_flat(png):
                    result.flat.append(png)
            for v in viewer.get_state().views:
                reports = [f"{r.severity}: {r.summary}" for r in v.reports]
                result.views.append((v.view_class, v.name, reports))
                result.errors += [
                    f"view {v.name!r}: {r.summary}" for r in v.reports if r.severity == "error"
                ]
            result.errors += [
                f"viewer {e.target}: {e.message}" for e in viewer.get_logs() if e.level == "ERROR"
            ]
        finally:
            viewer.quit()
    return result


def _size(text: str) -> str:
    w, _, h = text.partition("x")
    if not (w.isdigit() and h.isdigit() and int(w) > 0 and int(h) > 0):
        raise InvalidArgumentError(
            f"--size must be WIDTHxHEIGHT in pixels, e.g. 1600x1000; got {text!r}"
        )
    return text


def run(args: argparse.Namespace) -> int:
    path: Path = args.file
    _check_file(path)
    if args.screenshot is None:
        given = [
            f for f, v, d in (("--times", args.times, None), ("--size", args.size, _SIZE)) if v != d
        ]
        if given:
            raise InvalidArgumentError(
                f"{' and '.join(given)} {'sets' if len(given) == 1 else 'set'} the screenshots: "
                "give --screenshot DIR too"
            )
    if args.screenshot is not None:
        if args.screenshot.exists() and not args.screenshot.is_dir():
            raise InvalidArgumentError(
                f"cannot write --screenshot {args.screenshot}: it is a file, not a folder"
            )
        size = _size(args.size)
        if args.times is not None:
            bad = [t for t in args.times if not (t >= 0 and t < float("inf"))]
            if bad:
                raise InvalidArgumentError(f"--times must be finite and >= 0 s, got {bad}")
            times = list(args.times)
        else:
            lo, hi = sim_time_span_s(path)
            times = [lo + f * (hi - lo) for f in DEFAULT_TIME_FRACTIONS]
        shots = screenshots(path, args.screenshot, times, size=size)
        for view_class, name, reports in shots.views:
            print(f"view {view_class:>13} {name!r}: {'; '.join(reports) or 'no reports'}")
        for f in shots.files:
            print(f"wrote {f}" + ("  (flat: nothing drawn)" if f in shots.flat else ""))
        for e in shots.errors:
            print(f"error: {e}", file=sys.stderr)
        return 0 if shots.ok else 1
    rerun = _rerun_executable()
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        check = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True)
        if check.returncode != 0:
            reason = (check.stderr.strip().splitlines() or ["rerun rrd verify failed"])[-1]
            raise InvalidArgumentError(f"{path} is not a valid Rerun recording: {reason}")
        print(f"{path}: a valid Rerun recording ({path.stat().st_size / 1e6:.1f} MB).")
        print("No display here. To watch it, copy it to a machine with a screen and run:")
        print(f"    rerun {path.name}        (pip install rerun-sdk)")
        print("or serve it to a browser from here with:")
        print(f"    {rerun} --web-viewer {path}")
        print(f"or take screenshots here: gat-sim view {path} --screenshot DIR")
        return 0
    return subprocess.call([rerun, str(path)])
