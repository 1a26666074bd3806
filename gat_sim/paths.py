"""Where the installed assets live."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from gat_sim.errors import UnknownNameError

__all__ = ["MJCF_DIR", "mjcf_path"]

MJCF_DIR: Path = Path(str(resources.files("gat_sim.assets"))) / "mjcf"


def mjcf_path(relative: str) -> Path:
    """Absolute path of an MJCF asset, e.g. ``mjcf_path("robot/robot.xml")``.

    Raises:
        UnknownNameError: the file does not exist; the message lists the available XML files.
    """
    path = MJCF_DIR / relative
    if not path.is_file():
        valid = sorted(str(p.relative_to(MJCF_DIR)) for p in MJCF_DIR.rglob("*.xml"))
        raise UnknownNameError("MJCF asset", relative, valid)
    return path
