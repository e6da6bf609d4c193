"""An output folder written as one set: its lock, the staging folder, the record of the set, the commit.

    kinds = FileKinds(("sweep.json", "runs.csv", r"runs/run_\\d{6}\\.json"), last="sweep.json", folders=("runs",))
    with OutputFolder(out, kinds) as folder:        # locks out/, opens out/.wmr-run-<pid>/
        (folder.staging / "runs.csv").write_text(text)
        folder.commit()                              # the new set replaces the earlier one

The run's result store (:class:`~orchestrate.results.store.ResultStore`), ``simulate``, the sweeps and
the robustness study write their folders through this one implementation. What it guarantees:

* **Lock.** ``out/.wmr-lock`` is held with ``flock`` while the folder is open (the kernel releases it
  when the process ends, also by SIGKILL); a second writer gets :class:`OutputLockedError` naming the
  folder and the holder (pid, start time, command line), read from the lock file. The lock file is
  opened with ``O_NOFOLLOW`` and must be a regular file with one link holding nothing or a lock record
  of this program: a symbolic link, a FIFO, a folder, a hard link to another file or a file with
  other content is refused in one line (never truncated). After the lock is taken its inode is
  compared with the path's, and the lock taken again if they differ: so the holder can remove the
  lock file when it ends (the file is gone after every run that ended), and a writer that opened the
  old file meanwhile does not hold a lock on a removed file beside a writer holding the new one.
  A process killed by SIGKILL leaves the lock file, with the name of its staging folder in it.
* **One set.** Files are written into the staging folder ``out/.wmr-run-<pid>/`` (another
  ``.wmr-run-<pid>-*`` name if that one is taken by something else). :meth:`OutputFolder.commit`
  then -- with SIGINT, SIGTERM and SIGHUP held back -- writes the record of the old and the new
  files, removes the earlier set's summary (:attr:`FileKinds.last`), removes the earlier set's
  other files, renames the new ones in, writes the record of the new set, and renames the new
  summary in last. A kill at any point leaves either no summary or a summary whose files are all
  there, and a record that covers every file of either set.
* **The proof of what it wrote.** The record ``out/.wmr-set.json`` lists each file of the committed
  set by its path relative to ``out`` with its size and modification time in nanoseconds (which a
  rename keeps; ``cp -a`` and ``rsync -a`` too). A file counts as written by an earlier set only if
  its name is one of the set's kinds (plain names, at most one folder deep, no ``..``, no absolute
  path), it is a regular file (``lstat``: not a link) in real folders inside ``out``, and its size
  and time are those recorded. Nothing else is ever removed or replaced: a ``summary.json`` with
  any ``files`` list, a record copied from another folder, a file edited since, a link or a FIFO at
  a name of the set prove nothing. A folder that holds files at the set's names which are not
  proven is refused when it is opened (one line naming them: move them or choose another folder),
  before anything is computed; one that appears during the run keeps the new set in the staging
  folder and says so. (The proof is against files that are planted, copied or left over, not
  against someone forging a record with another file's exact size and nanosecond time.)
* **A killed writer's leftovers.** The next writer -- holding the lock, so no live writer is there --
  removes the staging folder the killed one recorded in the lock file (the same folder: device and
  inode) with one :class:`StaleRunWarning` line, and only the files in it of the set's kinds, its
  scratch files and its temporary files; a folder holding anything else is left, said once. A
  ``.wmr-run-*`` entry no lock names (planted, a link) is never touched, and blocks nobody.

**Why not filelock.** ``filelock`` 4.7 (with the ``O_NOFOLLOW`` fixes of CVE-2025-68146 and
CVE-2026-22701) was weighed for the lock and not adopted, for three differences measured on it:
its ``UnixFileLock`` leaves the lock file after every release, by design ("the file stays in place
on release so waiters share the same inode"), where issue 23 asks for it gone after a run that
ended -- this lock can remove it because it compares the locked inode with the path's after
``flock`` and locks again if they differ; it takes a FIFO or a hard link to another file at the
lock path as its lock file (only a symbolic link is refused, ``ELOOP``), where this lock writes the
holder's record into the file and must refuse both; and it keeps no holder record (pid, command,
staging folders), which the refusal's one line and the removal of a killed writer's staging folder
read.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import stat
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from orchestrate.errors import WmrCosimError, signals_blocked

__all__ = ["LOCK_NAME", "SET_RECORD", "STAGING_PREFIX", "FileKinds", "OutputFolder", "OutputLock",
           "OutputLockedError", "OutputFolderError", "StaleRunWarning", "KeptFileWarning", "read_set_record"]

LOCK_NAME = ".wmr-lock"
SET_RECORD = ".wmr-set.json"
STAGING_PREFIX = ".wmr-run-"
RECORD_FORMAT = 1
#: Largest lock file and set record read (a lock record is ~200 bytes; a record ~60 bytes a file).
MAX_LOCK_BYTES = 1 << 16
MAX_RECORD_BYTES = 64 << 20
_STAGING_NAME = re.compile(re.escape(STAGING_PREFIX) + r"[A-Za-z0-9_]+(-[A-Za-z0-9_]+)?")
_TEMPORARY = re.compile(r"\.[A-Za-z0-9_.-]+\.[A-Za-z0-9_]+(\.part|\.[A-Za-z0-9]+)")
_OPEN_FLAGS = os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)

Stamp = tuple[int, int]


class OutputLockedError(WmrCosimError, BlockingIOError):
    """Another run is writing into the output folder."""


class OutputFolderError(WmrCosimError, OSError):
    """The output folder holds something this program did not write where it would write (one line)."""


class StaleRunWarning(UserWarning):
    """A staging folder of a run that ended without committing (killed) was found and removed."""


class KeptFileWarning(UserWarning):
    """A file at a name of the set that no earlier set can be shown to have written was left in place."""


@dataclass(frozen=True)
class FileKinds:
    """The files a set may hold: ``patterns`` (regular expressions matched against the whole path
    relative to the folder, ``/``-separated), the ``folders`` they may be in (one level), the summary
    renamed in ``last``, and ``scratch`` files that live only in the staging folder."""

    patterns: tuple[str, ...]
    last: str
    folders: tuple[str, ...] = ()
    scratch: tuple[str, ...] = ()
    _compiled: tuple[re.Pattern, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_compiled", tuple(re.compile(p) for p in self.patterns))

    @classmethod
    def of_names(cls, names: Sequence[str], last: str, scratch: Sequence[str] = ()) -> "FileKinds":
        """The kinds of a set of plain file names (no folders)."""
        return cls(tuple(re.escape(n) for n in names), last, (), tuple(scratch))

    def matches(self, rel: str) -> bool:
        """``rel`` is the path of a file of this set: plain names, at most one of :attr:`folders` deep."""
        parts = rel.split("/")
        if any(p in ("", ".", "..") for p in parts) or len(parts) > 2 or (len(parts) == 2 and parts[0] not in self.folders):
            return False
        return any(c.fullmatch(rel) for c in self._compiled)

    def is_leftover(self, rel: str) -> bool:
        """``rel`` may be left in a staging folder: a file of the set, a scratch file, a temporary one."""
        name = rel.rsplit("/", 1)[-1]
        return self.matches(rel) or rel in self.scratch or bool(_TEMPORARY.fullmatch(name))


def _stamp(st: os.stat_result) -> Stamp:
    return st.st_size, st.st_mtime_ns


def _regular_inside(out: Path, rel: str) -> os.stat_result | None:
    """``lstat`` of ``out/rel`` when every folder on the way is a real folder and the file a regular one."""
    parts = rel.split("/")
    if any(p in ("", ".", "..") for p in parts):
        return None
    path = out
    for i, part in enumerate(parts):
        path = path / part
        try:
            st = os.lstat(path)
        except OSError:
            return None
        if not (stat.S_ISREG(st.st_mode) if i == len(parts) - 1 else stat.S_ISDIR(st.st_mode)):
            return None
    return st


def _read_bounded(path: Path, limit: int, what: str) -> bytes | None:
    """The bytes of the regular file ``path`` (opened without following a link), None if there is none."""
    try:
        fd = os.open(path, os.O_RDONLY | _OPEN_FLAGS)
    except FileNotFoundError:
        return None
    except OSError as exc:
        why = "a symbolic link" if exc.errno == errno.ELOOP else (exc.strerror or str(exc))
        raise OutputFolderError(f"{path} is {why}, not {what} this program wrote: remove it") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_size > limit:
            raise OutputFolderError(f"{path} is not {what} this program wrote: remove it")
        return os.pread(fd, limit + 1, 0)
    finally:
        os.close(fd)


def read_set_record(out: str | Path) -> dict[str, list[Stamp]]:
    """The files of the set committed in ``out`` as ``{path relative to out: [(size, mtime_ns), ...]}``
    (``{}`` without a record; more than one stamp while a commit is between its renames).

    Parameters
    ----------
    out : str or Path
        The output folder.

    Returns
    -------
    dict
        The record's entries, unverified (:meth:`OutputFolder.earlier_files` checks them).

    Raises
    ------
    OutputFolderError
        ``out/.wmr-set.json`` is a link, not a regular file, too large, or not a record of this program.
    """
    path = Path(out) / SET_RECORD
    data = _read_bounded(path, MAX_RECORD_BYTES, "a record of a set")
    if data is None:
        return {}
    files = _parse_record(data)
    if files is None:
        raise OutputFolderError(f"{path} is not a record of a set this program wrote: remove it")
    return files


def _parse_record(data: bytes) -> dict[str, list[Stamp]] | None:
    """The entries of a record's bytes, None if they are not a record of this program's format."""
    try:
        obj = json.loads(data)
    except (ValueError, RecursionError):
        return None
    if not (isinstance(obj, dict) and obj.get("format") == RECORD_FORMAT and isinstance(obj.get("files"), dict)):
        return None
    files: dict[str, list[Stamp]] = {}
    for rel, stamps in obj["files"].items():
        if not isinstance(stamps, list):
            return None
        files[rel] = [(s[0], s[1]) for s in stamps
                      if isinstance(s, list) and len(s) == 2 and all(type(v) is int for v in s)]
    return files


class OutputLock:
    """``flock`` on ``folder/.wmr-lock``; the file says which run holds it and its staging folders
    (module docstring: opened ``O_NOFOLLOW``, regular files only, removed by the holder at the end)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.fd: int | None = None
        self.info: dict[str, Any] = {}

    def acquire(self) -> dict[str, Any]:
        """Take the lock; return what the lock file held before (the last holder's record, ``{}``)."""
        for _ in range(100):          # another writer removing the file between our open and our lock
            fd = self._open()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                other = self._parse(fd, quiet=True)
                os.close(fd)
                who = (f"pid {other.get('pid', '?')}, started {other.get('started', '?')}: "
                       f"{other.get('command', '?')}")
                raise OutputLockedError(f"output folder {self.folder} is in use by another run ({who})") from None
            except OSError as exc:
                os.close(fd)
                raise OutputFolderError(f"cannot lock {self.path}: {exc.strerror or exc}") from None
            try:
                now = os.lstat(self.path)
            except FileNotFoundError:
                now = None
            mine = os.fstat(fd)
            if now is None or (now.st_dev, now.st_ino) != (mine.st_dev, mine.st_ino):
                os.close(fd)          # locked a file its holder removed: take the one at the path now
                continue
            try:
                before = self._parse(fd, quiet=False)
            except BaseException:
                os.close(fd)
                raise
            self.fd = fd
            self.write({})
            return before
        raise OutputFolderError(f"cannot lock {self.path}: it keeps being replaced")

    def _open(self) -> int:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | _OPEN_FLAGS, 0o644)
        except OSError as exc:
            why = "a symbolic link" if exc.errno == errno.ELOOP else (exc.strerror or str(exc))
            raise OutputFolderError(f"{self.path} is {why}, not a lock of this program: not used (remove it)") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink > 1:      # (0 links: removed meanwhile, retried)
            os.close(fd)
            what = "a hard link to another file" if stat.S_ISREG(st.st_mode) else "not a regular file"
            raise OutputFolderError(f"{self.path} is {what}, not a lock of this program: not used (remove it)")
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        return fd

    def _parse(self, fd: int, quiet: bool) -> dict[str, Any]:
        data = os.pread(fd, MAX_LOCK_BYTES + 1, 0)
        if not data.strip():
            return {}
        try:
            info = json.loads(data)
            if isinstance(info, dict) and "pid" in info:
                return info
        except ValueError:
            pass
        if quiet:
            return {}
        raise OutputFolderError(f"{self.path} holds something that is not a lock of this program: "
                                f"not overwritten (remove it)")

    def write(self, extra: dict[str, Any]) -> None:
        """Write the holder's record (pid, start, command line) and ``extra`` into the held lock file."""
        self.info = {"pid": os.getpid(), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                     "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])} | extra
        data = json.dumps(self.info).encode()
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, data, 0)

    def release(self, remove: bool = True) -> None:
        """Drop the lock; with ``remove``, first remove the lock file (still holding it, and only if the
        path is still the file held)."""
        if self.fd is None:
            return
        if remove:
            with contextlib.suppress(OSError):
                now, mine = os.lstat(self.path), os.fstat(self.fd)
                if (now.st_dev, now.st_ino) == (mine.st_dev, mine.st_ino):
                    os.unlink(self.path)
        os.close(self.fd)          # closing drops the flock
        self.fd = None


def _staging_entry(path: Path) -> dict[str, Any]:
    st = os.lstat(path)
    return {"name": path.name, "dev": st.st_dev, "ino": st.st_ino}


class OutputFolder:
    """An output folder of one set of files (module docstring).

    Parameters
    ----------
    out : path
        The folder (created).
    kinds : FileKinds
        The files the set may hold.
    note : callable, optional
        ``note(staging, out) -> (what, where)``: what the :class:`StaleRunWarning` of a killed writer's
        staging folder tells of it (whose it was, what it held) and of the folder (where the last
        complete set is); default: how many files it held.
    on_stale : callable, optional
        ``on_stale(staging)``: called with a killed writer's staging folder before it is removed
        (a sweep resuming takes its finished runs).
    """

    def __init__(self, out: str | Path, kinds: FileKinds, *, note: Callable[[Path, Path], tuple[str, str]] | None = None,
                 on_stale: Callable[[Path], None] | None = None):
        self.out = Path(out)
        self.kinds = kinds
        self.lock = OutputLock(self.out)
        self.staging = self.out / f"{STAGING_PREFIX}{os.getpid()}"
        self.committed = False
        self._note, self._on_stale = note, on_stale
        self._keep = False                       # the staging folder holds a set that could not be committed
        self._pending: list[dict[str, Any]] = []   # killed writers' staging folders not removed whole
        self._open = False

    # -- open and close ---------------------------------------------------------------------
    def __enter__(self) -> "OutputFolder":
        self.open()
        return self

    def __exit__(self, etype, exc, tb) -> None:
        self.close()

    def open(self) -> None:
        """Create and lock the folder, refuse files in the way, remove a killed writer's staging folder,
        create this one's."""
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputFolderError(f"cannot write into output folder {self.out}: {exc.strerror or exc}") from None
        before = self.lock.acquire()
        keep_lock = bool(before.get("staging"))        # it names a killed writer's folder: for the next one
        try:
            _, foreign = self._survey()
            if foreign:
                shown = ", ".join(foreign[:4]) + (f" and {len(foreign) - 4} more" if len(foreign) > 4 else "")
                raise OutputFolderError(
                    f"output folder {self.out} holds {shown}, which no earlier run of this program can be shown to "
                    f"have written (no {SET_RECORD} record of it, or changed since): not replaced; move "
                    f"{'them' if len(foreign) > 1 else 'it'} away or choose another folder")
            self._remove_stale(before.get("staging", []))
            try:
                os.mkdir(self.staging, 0o755)     # mkdir never follows a link at the name
            except FileExistsError:               # taken by something no lock names: use another name
                self.staging = Path(tempfile.mkdtemp(prefix=f"{self.staging.name}-", dir=self.out))
            self.lock.write({"staging": [_staging_entry(self.staging), *self._pending]})
        except OSError as exc:
            self.lock.release(remove=not keep_lock and not self._pending)
            if isinstance(exc, WmrCosimError):
                raise
            raise OutputFolderError(f"cannot write into output folder {self.out}: {exc.strerror or exc}") from None
        except BaseException:
            self.lock.release(remove=not keep_lock and not self._pending)
            raise
        self._open = True

    def close(self) -> None:
        """Remove the staging folder (unless it holds a set that could not be committed) and the lock."""
        if not self._open:
            return
        self._open = False
        gone = True
        if not self._keep:
            gone = self._remove_tree(self.staging)
        else:
            gone = False
        self.lock.release(remove=gone and not self._pending)

    # -- what is there ------------------------------------------------------------------------
    def _present(self) -> list[str]:
        """Paths (relative) of the entries in the folder at the set's names: files of its kinds and
        what is inside its folders; a folder name taken by anything but a real folder counts as its name."""
        found = []
        with os.scandir(self.out) as it:
            entries = list(it)
        for e in entries:
            if e.name in self.kinds.folders:
                if e.is_dir(follow_symlinks=False):
                    with os.scandir(e.path) as inner:
                        found += [f"{e.name}/{i.name}" for i in inner if self.kinds.matches(f"{e.name}/{i.name}")]
                else:
                    found.append(e.name)
            elif self.kinds.matches(e.name):
                found.append(e.name)
        return sorted(found)

    def _survey(self) -> tuple[dict[str, Stamp], list[str]]:
        """(the earlier set's files proven by the record ``{path: stamp}``, the entries at the set's
        names that are not proven)."""
        proven: dict[str, Stamp] = {}
        for rel, stamps in read_set_record(self.out).items():
            if not self.kinds.matches(rel):
                continue
            st = _regular_inside(self.out, rel)
            if st is not None and _stamp(st) in stamps:
                proven[rel] = _stamp(st)
        return proven, [rel for rel in self._present() if rel not in proven]

    def earlier_files(self) -> list[str]:
        """The files of the earlier set in the folder that its record proves (relative paths)."""
        return sorted(self._survey()[0])

    # -- the commit -----------------------------------------------------------------------------
    def _staged(self) -> dict[str, Stamp]:
        """The files of the staging folder that belong to the set, with their stamps (scratch and
        temporary files removed; anything else is left in the staging folder and said)."""
        staged: dict[str, Stamp] = {}
        for rel in self._walk(self.staging):
            st = _regular_inside(self.staging, rel)
            if st is not None and self.kinds.matches(rel):
                staged[rel] = _stamp(st)
            elif st is not None and self.kinds.is_leftover(rel):
                os.unlink(self.staging / rel)
            else:
                self._keep = True
                warnings.warn(f"{self.staging / rel} is not a file of the set: not committed, left in {self.staging}",
                              KeptFileWarning, stacklevel=3)
        return staged

    def _walk(self, root: Path) -> list[str]:
        rels = []
        with os.scandir(root) as it:
            entries = list(it)
        for e in entries:
            if e.is_dir(follow_symlinks=False) and e.name in self.kinds.folders:
                with os.scandir(e.path) as inner:
                    rels += [f"{e.name}/{i.name}" for i in inner]
            else:
                rels.append(e.name)
        return sorted(rels)

    def _write_record(self, files: dict[str, list[Stamp]]) -> None:
        tmp = self.staging / f"{SET_RECORD}.part"
        data = json.dumps({"format": RECORD_FORMAT, "by": "wmr-cosim", "files": files}, separators=(",", ":"))
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _OPEN_FLAGS, 0o644)
        try:
            view, done = memoryview(data.encode()), 0
            while done < len(view):
                done += os.write(fd, view[done:])
        finally:
            os.close(fd)
        os.replace(tmp, self.out / SET_RECORD)

    def commit(self) -> list[str]:
        """Replace the earlier set by the staging folder's files (module docstring: the order, the proof).

        Returns
        -------
        list of str
            The files of the new set (relative paths).

        Raises
        ------
        OutputFolderError
            A file that no earlier set is proven to have written appeared at a name of the new set
            during the run; the new set stays in the staging folder (named in the message).
        """
        last = self.kinds.last
        with signals_blocked():
            new = self._staged()
            proven, foreign = self._survey()
            new_folders = {rel.split("/")[0] for rel in new if "/" in rel}
            in_way = [rel for rel in foreign if rel in new or rel in new_folders]
            if in_way:
                self._keep = True
                raise OutputFolderError(f"{self.out / in_way[0]} appeared during the run and is not a file of an "
                                        f"earlier run: not replaced; the new set is in {self.staging}")
            for rel in foreign:
                warnings.warn(f"kept {self.out / rel}: not written by an earlier run of this program (or changed "
                              f"since), and not part of the new set", KeptFileWarning, stacklevel=2)
            union = {rel: [stamp] for rel, stamp in proven.items()}
            for rel, stamp in new.items():
                union.setdefault(rel, []).append(stamp)
            self._write_record(union)
            if last in proven:
                os.unlink(self.out / last)
            for rel in sorted(proven):
                if rel not in new and rel != last:
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(self.out / rel)
            for folder in self.kinds.folders:
                if folder not in new_folders and _regular_inside(self.out, folder) is None:
                    with contextlib.suppress(OSError):
                        if stat.S_ISDIR(os.lstat(self.out / folder).st_mode):
                            os.rmdir(self.out / folder)     # only if empty: what is not ours stays
            for folder in sorted(new_folders):
                with contextlib.suppress(FileExistsError):
                    os.mkdir(self.out / folder, 0o755)
            for rel in sorted(new):
                if rel != last:
                    os.replace(self.staging / rel, self.out / rel)
            self._write_record({rel: [stamp] for rel, stamp in new.items()})
            if last in new:
                os.replace(self.staging / last, self.out / last)
        self.committed = True
        return sorted(new)

    # -- a killed writer's leftovers ----------------------------------------------------------------
    def _remove_tree(self, folder: Path) -> bool:
        """Remove the files of a staging folder that this program writes there, then the folder;
        True if it is gone (anything else keeps it)."""
        try:
            rels = self._walk(folder)
        except FileNotFoundError:
            return True
        except OSError:
            return False
        for rel in rels:
            if _regular_inside(folder, rel) is not None and self.kinds.is_leftover(rel):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(folder / rel)
        for sub in self.kinds.folders:
            with contextlib.suppress(OSError):
                if stat.S_ISDIR(os.lstat(folder / sub).st_mode):
                    os.rmdir(folder / sub)
        try:
            os.rmdir(folder)
        except FileNotFoundError:
            return True
        except OSError:
            return False
        return True

    def _remove_stale(self, entries: Any) -> None:
        """Remove the staging folders the lock file names (a killed writer's), if they are the same
        folders (device and inode), each with one warning line."""
        for entry in entries if isinstance(entries, list) else []:
            if not (isinstance(entry, dict) and isinstance(entry.get("name"), str)
                    and _STAGING_NAME.fullmatch(entry["name"])):
                continue
            folder = self.out / entry["name"]
            try:
                st = os.lstat(folder)
            except OSError:
                continue
            if not stat.S_ISDIR(st.st_mode) or (st.st_dev, st.st_ino) != (entry.get("dev"), entry.get("ino")):
                continue
            if self._on_stale is not None:
                self._on_stale(folder)
            what, where = (self._note(folder, self.out) if self._note is not None else
                           (f"{folder} was left by a run killed before it finished ({len(self._walk(folder))} "
                            f"files)", f"{self.out} holds the last complete set, if any"))
            if self._remove_tree(folder):
                warnings.warn(f"{what}: removed; {where}", StaleRunWarning, stacklevel=4)
            else:
                self._pending.append({"name": folder.name, "dev": st.st_dev, "ino": st.st_ino})
                warnings.warn(f"{what}: left in place, it holds files this program did not write; {where}",
                              StaleRunWarning, stacklevel=4)
