"""Crash-safe, resumable result files: one JSON object per line, appended as each run finishes.

A suite calls :meth:`ResultsLog.done` to skip the runs an interrupted earlier invocation finished,
and :meth:`ResultsLog.append` after each run. Every line is flushed and fsync'ed before the next
run starts, so a kill at any moment loses at most the run in flight; a torn last line (killed
mid-write) is ignored on reading and overwritten on the next append.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable, Hashable, Iterator, Mapping
from pathlib import Path
from typing import Any

from gat_sim.errors import InvalidArgumentError

__all__ = ["ResultsLog", "output_dir"]

log = logging.getLogger(__name__)


def output_dir(path: str | Path) -> Path:
    """Create an output folder with its parents and return it.

    Raises:
        InvalidArgumentError: the folder cannot be created (a file in the way, no permission);
            the message names the path, so a command's ``--out`` error is one line.
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InvalidArgumentError(f"cannot create output folder {out}: {err.strerror}") from None
    return out


class ResultsLog:
    """An append-only JSONL file of run records.

    Args:
        path: The ``.jsonl`` file; created with its folder on the first append.
        key: Function of a record that identifies its run (e.g. ``(method, size, seed)``).
    """

    def __init__(self, path: str | Path, key: Callable[[Mapping[str, Any]], Hashable]) -> None:
        self.path = Path(path)
        self.key = key
        self._valid_bytes = 0  # length of the prefix made of complete, parseable lines

    def records(self) -> Iterator[dict[str, Any]]:
        """The complete records in file order (a torn last line is skipped with a warning)."""
        if not self.path.exists():
            self._valid_bytes = 0
            return
        offset = 0
        with self.path.open("rb") as fh:
            for raw in fh:
                if not raw.endswith(b"\n"):
                    log.warning("%s: ignoring a torn last line (%d bytes)", self.path, len(raw))
                    break
                try:
                    record = json.loads(raw)
                except json.JSONDecodeError:
                    log.warning("%s: ignoring an unreadable line at byte %d", self.path, offset)
                    break
                offset += len(raw)
                yield record
        self._valid_bytes = offset

    def done(self) -> set[Hashable]:
        """Keys of the runs already recorded."""
        return {self.key(r) for r in self.records()}

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record durably (after dropping any torn tail left by a crash)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in self.records():  # sets _valid_bytes
            pass
        line = json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n"
        with self.path.open("ab") as fh:
            fh.truncate(self._valid_bytes)
            fh.write(line.encode())
            fh.flush()
            os.fsync(fh.fileno())
        self._valid_bytes += len(line.encode())
