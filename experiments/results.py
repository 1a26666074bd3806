"""Crash-safe output files: resumable JSONL result logs, and atomic writes of summaries and tables.

A suite calls :meth:`ResultsLog.done` to skip the runs an interrupted earlier invocation finished,
and :meth:`ResultsLog.append` (or :meth:`ResultsLog.append_many`) after each run. Every write is
flushed and fsync'ed before the next run starts, so a kill at any moment loses at most the run in
flight; a torn last line (killed mid-write) is ignored on reading and overwritten on the next
append. A whole line in the middle that is not a record (not JSON, not a JSON object, or without
the fields its key reads) is skipped with a warning and left in place: the records after it still
count, and nothing after it is ever truncated. The key of a record must name everything that
identifies its run (the method included): a run whose record is torn is then redone, never taken
for done because a sibling record is whole.

A resume must not take a run made with other settings for done (another instruction text under
the same id, another execution mode, another K_max). A suite names, per record, the settings its
own invocation would write into that run's record (``settings``); :meth:`ResultsLog.done` refuses
a record that holds another value with :class:`~gat_sim.errors.InvalidArgumentError`, naming the
run, the field and both values. A record without the field (written before the suite recorded
it) is taken for done unchecked, with one warning.

Every summary, table and figure a command writes goes through :func:`write_atomic` (a temporary
file in the same folder, fsync'ed, then ``os.replace``): a reader, or a rerun after a kill, sees
the old file or the new one, never half of one. :func:`remove_stale` drops a previous run's
outputs before a new run starts writing beside them.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "ResultsLog",
    "check_output_dir",
    "output_dir",
    "remove_stale",
    "write_atomic",
    "write_json_atomic",
]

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


def check_output_dir(path: str | Path) -> Path:
    """Check, creating nothing, that :func:`output_dir` could create ``path``: its nearest
    existing ancestor is a folder this process may write in (or ``path`` is one already).

    A command checks its ``--out`` this way before its slow work, and creates it only once its
    input is accepted, so a refused input leaves no empty folder behind.

    Raises:
        InvalidArgumentError: a file in the way, or a folder this process may not write in; the
            message names the path, as :func:`output_dir`'s does.
    """
    out = Path(path)
    if out.is_dir():
        return out
    parent = out
    while not parent.exists():
        if parent.parent == parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise InvalidArgumentError(f"cannot create output folder {out}: Not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InvalidArgumentError(f"cannot create output folder {out}: Permission denied")
    return out


def write_atomic(path: str | Path, data: str | bytes | Callable[[Path], None]) -> Path:
    """Write a file atomically: all of it or, after a crash at any moment, the old file untouched.

    Args:
        path: The file to (over)write; its folder must exist.
        data: Text (written as UTF-8), bytes, or a function that writes the file at the temporary
            path it is given (e.g. ``lambda p: fig.savefig(p, format="png")``).

    Raises:
        InvalidArgumentError: the file cannot be written (the message names it and why).
    """
    target = Path(path)
    try:
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as err:
        raise InvalidArgumentError(f"cannot write {target}: {err.strerror}") from None
    tmp = Path(tmp_name)
    try:
        if callable(data):
            os.close(fd)
            data(tmp)
            with tmp.open("rb+") as fh:
                os.fsync(fh.fileno())
        else:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
                fh.flush()
                os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode a plain open() would have.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise InvalidArgumentError(f"cannot write {target}: {err.strerror}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def write_json_atomic(path: str | Path, doc: Any, *, indent: int | None = 2) -> Path:
    """:func:`write_atomic` of a JSON document (NaN and infinities refused: not valid JSON)."""
    return write_atomic(path, json.dumps(doc, indent=indent, allow_nan=False) + "\n")


def remove_stale(paths: Iterable[str | Path]) -> list[Path]:
    """Delete a previous run's outputs (those that exist) before a new run writes beside them.

    Returns the paths removed. A command calls it once its input is validated and before it
    starts writing, so an interrupted rerun never leaves an old summary beside a new recording.
    """
    removed = []
    for p in paths:
        path = Path(p)
        if path.is_file():
            try:
                path.unlink()
            except OSError as err:
                raise InvalidArgumentError(f"cannot remove stale {path}: {err.strerror}") from None
            removed.append(path)
            log.info("removed %s of a previous run", path)
    return removed


class ResultsLog:
    """An append-only JSONL file of run records.

    Args:
        path: The ``.jsonl`` file; created with its folder on the first append.
        key: Function of a record that identifies its run (e.g. ``(method, size, seed)``).
        settings: Function of a record: the fields, with their values, that this invocation
            writes into the record of that run (module docstring); None: nothing is checked.
    """

    def __init__(
        self,
        path: str | Path,
        key: Callable[[Mapping[str, Any]], Hashable],
        *,
        settings: Callable[[Mapping[str, Any]], Mapping[str, Any]] | None = None,
    ) -> None:
        self.path = Path(path)
        self.key = key
        self.settings = settings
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
                start, offset = offset, offset + len(raw)
                # A whole line that is no record (edited by hand, a disk error, another file) is
                # skipped and kept: the records after it are still read, nothing is truncated.
                try:
                    record = json.loads(raw)
                except json.JSONDecodeError:
                    log.warning("%s: skipping an unreadable line at byte %d", self.path, start)
                    continue
                try:
                    if not isinstance(record, dict):
                        raise TypeError(f"a JSON {type(record).__name__}, not an object")
                    self.key(record)
                except (KeyError, TypeError, ValueError) as err:
                    log.warning(
                        "%s: skipping the line at byte %d, not a record of this log: %s",
                        self.path,
                        start,
                        f"no field {err}" if isinstance(err, KeyError) else err,
                    )
                    continue
                yield record
        self._valid_bytes = offset

    def done(self) -> set[Hashable]:
        """Keys of the runs already recorded.

        Raises:
            InvalidArgumentError: a record holds another value of a setting than this invocation
                would write for its run (module docstring).
        """
        keys: set[Hashable] = set()
        unchecked: set[str] = set()
        for r in self.records():
            key = self.key(r)
            for field, value in (self.settings(r) if self.settings else {}).items():
                if field not in r:
                    unchecked.add(field)
                elif r[field] != value:
                    raise InvalidArgumentError(
                        f"{self.path} holds the run {key} made with {field}={r[field]!r}, and "
                        f"this run asks for {field}={value!r}: write to another --out, or "
                        "delete the file to run everything again"
                    )
            keys.add(key)
        if unchecked:
            log.warning(
                "%s: records without %s (written before it was recorded) are taken for done "
                "unchecked",
                self.path,
                ", ".join(sorted(unchecked)),
            )
        return keys

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record durably (after dropping any torn tail left by a crash)."""
        self.append_many([record])

    def append_many(self, records: Iterable[Mapping[str, Any]]) -> None:
        """Write records in one write and one fsync (after dropping any torn tail).

        One write makes a torn pair rare, not impossible (a kill or a power cut can land inside
        it): the key, not the grouping, is what makes a resume redo a torn record.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in self.records():  # sets _valid_bytes
            pass
        data = b"".join(
            (json.dumps(r, separators=(",", ":"), allow_nan=False) + "\n").encode() for r in records
        )
        with self.path.open("ab") as fh:
            fh.truncate(self._valid_bytes)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        self._valid_bytes += len(data)
