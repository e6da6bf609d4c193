"""The output folder (``orchestrate.results.outdir``) and the result store on it never remove, truncate
or replace a file they did not write: planted ``summary.json`` lists, forged or copied set records,
planted lock files and staging folders, a kill at any point of the commit.

What is checked is the file system itself: real files, links, FIFOs and hard links are planted with
their bytes known, and every one is read back after the store ran (or refused). The races are real
processes (``os.fork``) ending at a chosen point with ``os._exit`` -- what SIGKILL leaves.
"""

from __future__ import annotations

import json
import os
import stat
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import orchestrate.results.outdir as outdir
from orchestrate.errors import WmrCosimError
from orchestrate.results.outdir import (LOCK_NAME, SET_RECORD, FileKinds, OutputFolder, OutputFolderError, OutputLock,
                                        OutputLockedError, read_set_record)
from orchestrate.results.store import RUN_FILES, ResultStore

NAMES = ("time", "x", "y", "theta")


def write_run(out: Path, rows: int, extra: dict[str, str] | None = None) -> None:
    """A run's set through the store: result.csv of ``rows`` rows, summary.json and ``extra`` texts."""
    data = np.column_stack([np.arange(rows) * 0.1, np.ones((rows, 3))])
    with ResultStore(out, plots=False) as store:
        for name, text in (extra or {}).items():
            store.add_text(name, text)
        store.start(NAMES, {"stop_time": 10.0}, rows)
        store.write(data)
        store.finish("completed", {})


def snapshot(root: Path) -> dict[str, bytes | str]:
    """Every entry under ``root`` (not following links): a file's bytes, a link's target, a FIFO's kind."""
    seen = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath) / name
            mode = os.lstat(p).st_mode
            key = str(p.relative_to(root))
            if stat.S_ISLNK(mode):
                seen[key] = "link -> " + os.readlink(p)
            elif stat.S_ISREG(mode):
                seen[key] = p.read_bytes()
            elif stat.S_ISFIFO(mode):
                seen[key] = "fifo"
            elif stat.S_ISDIR(mode):
                seen[key] = "dir"
    return seen


def set_files(out: Path) -> list[str]:
    """The folder's entries but the program's own hidden ones (record, lock, staging folders)."""
    return sorted(p.name for p in out.iterdir() if not p.name.startswith(".wmr"))


# -- a planted summary.json proves nothing ----------------------------------------------------------

@pytest.mark.parametrize("listed", [["../notes.md"], ["notes.md", "result.csv"], ["sub"], ["/etc/hostname"]])
def test_a_planted_summary_json_makes_the_store_remove_nothing(tmp_path, listed):
    """Before: ``run`` unlinked every name the folder's summary.json listed ("../notes.md" removed a
    file beside the folder; a folder listed ended the commit half done with the folder emptied)."""
    out = tmp_path / "o"
    write_run(out, 5)
    (tmp_path / "notes.md").write_text("beside")
    (out / "notes.md").write_text("inside")
    (out / "sub").mkdir()
    (out / "sub" / "keep.txt").write_text("kept")
    summary = json.loads((out / "summary.json").read_text()) | {"files": listed}
    (out / "summary.json").write_text(json.dumps(summary))
    before = snapshot(tmp_path)
    with pytest.raises(OutputFolderError) as err:
        write_run(out, 7)
    assert len(str(err.value).splitlines()) == 1 and "summary.json" in str(err.value)
    assert snapshot(tmp_path) == before                       # nothing removed, nothing replaced


def test_a_planted_summary_json_in_a_fresh_folder_is_refused_before_the_run(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"files": ["../notes.md"]}))
    (tmp_path / "notes.md").write_text("beside")
    before = snapshot(tmp_path)
    with pytest.raises(OutputFolderError, match="no earlier run of this program can be shown to have written"):
        ResultStore(out, plots=False).__enter__()
    assert snapshot(tmp_path) == before and not (out / LOCK_NAME).exists()


def test_a_record_copied_from_another_folder_proves_nothing(tmp_path):
    """Two runs' sets: the record of one copied into the other's folder does not match its files'
    stamps (their nanosecond times differ), so the folder is refused and nothing removed."""
    a, b = tmp_path / "a", tmp_path / "b"
    write_run(a, 5)
    time.sleep(0.01)
    write_run(b, 5)
    (b / SET_RECORD).write_bytes((a / SET_RECORD).read_bytes())
    before = snapshot(tmp_path)
    with pytest.raises(OutputFolderError):
        write_run(b, 3)
    assert snapshot(tmp_path) == before


def test_a_file_edited_since_its_run_is_not_replaced(tmp_path):
    """The earlier set had scenario.toml; the user edited it: it is the user's now, so the folder is
    refused in one line naming it, and the file keeps the user's text."""
    out = tmp_path / "o"
    write_run(out, 5, {"scenario.toml": "a = 1\n"})
    folder = OutputFolder(out, FileKinds.of_names(RUN_FILES, "summary.json"))
    with folder:
        pass                                                  # a clean folder opens
    (out / "scenario.toml").write_text("a = 2  # mine now\n")
    with pytest.raises(OutputFolderError, match="scenario.toml"):
        write_run(out, 3)
    assert (out / "scenario.toml").read_text() == "a = 2  # mine now\n"


@pytest.mark.parametrize("plant", ["folder", "link", "outside"])
def test_a_record_listing_a_folder_a_link_or_a_file_outside_removes_none(tmp_path, plant):
    """The folder's own record, with one forged entry carrying the real stamps of a folder, of a link
    (to a file outside) or of a file outside the folder: none of them is a regular file of the set's
    kinds inside the folder, so none is proven; a folder or a link at a name of the set is refused,
    a path outside is ignored -- and nothing is removed either way."""
    out = tmp_path / "o"
    write_run(out, 5)
    (tmp_path / "victim.txt").write_text("outside")
    forged = read_set_record(out)
    if plant == "folder":
        (out / "result.mat").mkdir()
        (out / "result.mat" / "data").write_text("a folder at a name of the set")
        rel, p = "result.mat", out / "result.mat"
    elif plant == "link":
        (out / "overview.png").symlink_to(tmp_path / "victim.txt")
        rel, p = "overview.png", out / "overview.png"
    else:
        rel, p = "../victim.txt", tmp_path / "victim.txt"
    s = os.stat(p)
    forged[rel] = [[s.st_size, s.st_mtime_ns]]
    (out / SET_RECORD).write_text(json.dumps({"format": 1, "files": forged}))
    before = {k: v for k, v in snapshot(tmp_path).items() if plant == "outside" or not k.startswith("o/")
              or k[2:] in ("result.mat", "result.mat/data", "overview.png")}
    if plant == "outside":
        write_run(out, 3)
    else:
        with pytest.raises(OutputFolderError, match=rel):
            write_run(out, 3)
        before = snapshot(tmp_path)
    after = snapshot(tmp_path)
    assert all(after.get(k) == v for k, v in before.items() if not k.startswith("o/") or plant != "outside")
    assert (tmp_path / "victim.txt").read_text() == "outside"


_names = st.one_of(st.sampled_from(["../notes.md", "../../etc/passwd", "/etc/hostname", "notes.md", "sub", "sub/x",
                                    ".", "..", "", "result.csv", "summary.json", "overview.png", "runs/run_000001.json",
                                    "result.csv/..", "./result.csv", "result.csv\x00", LOCK_NAME, SET_RECORD]),
                   st.text(min_size=0, max_size=12))
_plain = st.text(alphabet="abcdefghijklmnopqrstuvwxyz._", min_size=1, max_size=10).filter(
    lambda n: n not in (".", "..") and not n.startswith(".wmr"))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(listed=st.lists(_names, max_size=6), forged=st.one_of(st.none(), st.dictionaries(_names, st.lists(
       st.lists(st.integers(-2, 2 ** 62), min_size=2, max_size=2), max_size=2), max_size=6)),
       inside=st.lists(st.one_of(_plain, st.sampled_from(["overview.png", "result.mat", "notes.md"])),
                       max_size=4, unique=True),
       plant_summary=st.booleans())
def test_nothing_the_store_did_not_write_is_ever_removed(tmp_path_factory, listed, forged, inside, plant_summary):
    """Any planted summary.json ``files`` list, any forged record, any user files inside and beside the
    folder: after a second run's store (committed or refused), every file the stores did not write is
    there with its bytes; a refusal is one line and leaves the earlier set whole; a commit leaves
    exactly the new set's files (summary.json's list) beside the user's."""
    root = tmp_path_factory.mktemp("h")
    out = root / "o"
    write_run(out, 4)
    written = set(set_files(out))
    (root / "notes.md").write_text("beside")
    (root / "sub").mkdir()
    (root / "sub" / "x").write_text("beside, in a folder")
    for name in inside:
        if name not in written:
            (out / name).write_text(f"user's {name}")
    if plant_summary:
        s = json.loads((out / "summary.json").read_text())
        (out / "summary.json").write_text(json.dumps(s | {"files": listed}))
    if forged is not None:
        (out / SET_RECORD).write_text(json.dumps({"format": 1, "files": forged}))
    ours = {n for n in written} | {SET_RECORD, "summary.json"}
    before = {k: v for k, v in snapshot(root).items() if not (k.startswith("o/") and k[2:] in ours)}
    earlier = snapshot(out)
    try:
        write_run(out, 6)
    except WmrCosimError as exc:
        assert len(str(exc).splitlines()) == 1
        assert snapshot(out) == earlier                       # refused: the earlier set whole
    else:
        s = json.loads((out / "summary.json").read_text())
        assert s["rows"] == 6
        user = {n for n in inside if n not in written}
        assert set(set_files(out)) == set(s["files"]) | user  # the new set and the user's files, nothing else
    after = snapshot(root)
    assert all(after.get(k) == v for k, v in before.items()), [k for k, v in before.items() if after.get(k) != v]


# -- a kill at any point of the commit --------------------------------------------------------------

def _commit_in_child_killed_at(out: Path, k: int) -> int:
    """Fork; the child commits a run's set (torques.png and scenario.toml, 9 rows) and ends with
    ``os._exit`` at its ``k``-th rename or unlink in the folder (what SIGKILL leaves); the exit code."""
    pid = os.fork()
    if pid == 0:
        try:
            calls = {"n": 0}
            real_replace, real_unlink = os.replace, os.unlink

            def counted(real):
                def call(*args, **kw):
                    if calls["n"] == k:
                        os._exit(7)
                    calls["n"] += 1
                    return real(*args, **kw)
                return call

            outdir.os.replace, outdir.os.unlink = counted(real_replace), counted(real_unlink)
            write_run(out, 9, {"torques.png": "new plot", "scenario.toml": "new = 1\n"})
            os._exit(0)
        except BaseException:
            os._exit(3)
    return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])


def test_a_kill_between_the_renames_never_leaves_a_summary_of_files_that_are_not_there(tmp_path):
    """At every point of the commit: if summary.json is there, every file it lists is there and is of
    its run (result.csv has its rows), and the next run proves the leftovers and commits cleanly.
    torques.png sorts after summary.json: a commit renaming in alphabetical order fails here."""
    ends = []
    for k in range(40):
        out = tmp_path / f"k{k}"
        write_run(out, 4, {"result.mat": "old mat", "motors.png": "old plot"})
        code = _commit_in_child_killed_at(out, k)
        assert code in (0, 7), code
        ends.append(code)
        if (out / "summary.json").exists():
            s = json.loads((out / "summary.json").read_text())
            assert all((out / f).is_file() for f in s["files"]), (k, s["files"], set_files(out))
            rows = len((out / "result.csv").read_text().splitlines()) - 1
            assert rows == s["rows"], (k, rows, s["rows"])
        write_run(out, 2)                                   # the next run: not refused, not blocked
        s = json.loads((out / "summary.json").read_text())
        assert s["rows"] == 2 and set_files(out) == sorted(s["files"]) == ["result.csv", "summary.json"], k
        if code == 0:
            break
    assert ends[-1] == 0 and ends.count(7) >= 8               # the child got through the whole commit at last


# -- the lock file -------------------------------------------------------------------------------

def test_a_planted_lock_symlink_is_refused_and_its_target_untouched(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (out / LOCK_NAME).symlink_to(victim)
    with pytest.raises(OutputFolderError, match="symbolic link"):
        write_run(out, 3)
    assert victim.read_text() == "precious" and os.path.islink(out / LOCK_NAME)


@pytest.mark.parametrize("plant", ["fifo", "hardlink", "hardlink to an empty file", "foreign", "folder"])
def test_a_lock_name_holding_anything_but_a_lock_is_refused_untouched(tmp_path, plant):
    """(An empty file hard-linked at the lock's name would otherwise take the lock record: the user's file.)"""
    out = tmp_path / "o"
    out.mkdir()
    lock = out / LOCK_NAME
    victim = tmp_path / "victim.txt"
    victim.write_text("" if "empty" in plant else "precious")
    if plant == "fifo":
        os.mkfifo(lock)
    elif plant.startswith("hardlink"):
        os.link(victim, lock)
    elif plant == "foreign":
        lock.write_text("my notes, not a lock")
    else:
        lock.mkdir()
    before = snapshot(tmp_path)
    with pytest.raises(OutputFolderError) as err:
        write_run(out, 3)
    assert len(str(err.value).splitlines()) == 1 and LOCK_NAME in str(err.value)
    assert snapshot(tmp_path) == before


def test_the_lock_file_is_gone_after_a_run_that_ended(tmp_path):
    out = tmp_path / "o"
    write_run(out, 3)
    assert not (out / LOCK_NAME).exists()
    with pytest.raises(RuntimeError):
        with ResultStore(out, plots=False) as store:
            store.start(NAMES, {"stop_time": 1.0}, 3)
            raise RuntimeError("a failure")
    assert not (out / LOCK_NAME).exists() and json.loads((out / "summary.json").read_text())["status"] == "failed"


def test_a_second_writer_names_the_holder(tmp_path):
    out = tmp_path / "o"
    with OutputFolder(out, FileKinds.of_names(["a.txt"], "a.txt")):
        with pytest.raises(OutputLockedError, match=f"in use by another run \\(pid {os.getpid()}, started "):
            OutputFolder(out, FileKinds.of_names(["a.txt"], "a.txt")).open()


def test_removing_the_lock_file_at_the_end_lets_no_two_writers_hold_it(tmp_path):
    """Four processes take and drop the lock as fast as they can for 3 s, each holder removing the file
    as it ends; inside, each creates a marker with O_EXCL: a second holder at the same time fails it.
    A lock that did not compare the locked file with the path's (taking a removed file's lock) lets
    two hold it within a few hundred rounds."""
    out = tmp_path / "o"
    out.mkdir()
    marker = out / "inside"
    pids = []
    for _ in range(4):
        pid = os.fork()
        if pid == 0:
            code, rounds, t_end = 0, 0, time.monotonic() + 3.0
            try:
                while time.monotonic() < t_end:
                    lock = OutputLock(out)
                    try:
                        lock.acquire()
                    except OutputLockedError:
                        continue
                    try:
                        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                    except FileExistsError:
                        code = 9                       # two holders at once
                        break
                    os.close(fd)
                    os.unlink(marker)
                    rounds += 1
                    lock.release(remove=True)
            except BaseException:
                code = 3
            os._exit(code if code else (0 if rounds else 4))
        pids.append(pid)
    codes = [os.waitstatus_to_exitcode(os.waitpid(p, 0)[1]) for p in pids]
    assert codes == [0, 0, 0, 0], codes


# -- staging folders -------------------------------------------------------------------------------

def test_a_planted_staging_link_blocks_nothing_and_is_not_followed(tmp_path):
    """Before: a ``.wmr-run-*`` symlink to a folder made every later run fail (rmtree on a link)."""
    out = tmp_path / "o"
    out.mkdir()
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "result.csv").write_text("the user's own")
    (out / ".wmr-run-123").symlink_to(target)
    (out / f".wmr-run-{os.getpid()}").symlink_to(target)        # even at this process's own name
    (out / ".wmr-run-456").mkdir()
    (out / ".wmr-run-456" / "result.csv").write_text("a folder no lock names")
    before = snapshot(tmp_path)
    write_run(out, 3)
    write_run(out, 4)
    after = snapshot(tmp_path)
    assert all(after[k] == v for k, v in before.items() if not k.startswith("o/") or ".wmr-run" in k)
    assert json.loads((out / "summary.json").read_text())["rows"] == 4


def test_a_killed_writers_staging_folder_keeps_what_is_not_its_own(tmp_path):
    """A writer killed (``os._exit``) with its staging folder open; a user then drops a file into it:
    the next writer removes the writer's files, leaves the folder with the user's file, says so."""
    out = tmp_path / "o"
    pid = os.fork()
    if pid == 0:
        try:
            with ResultStore(out, plots=False) as store:
                store.start(NAMES, {"stop_time": 1.0}, 3)
                store.write(np.zeros((3, 4)))
                os._exit(0)
        finally:
            os._exit(3)
    assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
    staging = out / f".wmr-run-{pid}"
    assert (staging / "result.csv").is_file() and (out / LOCK_NAME).is_file()
    (staging / "mine.txt").write_text("the user's")
    with pytest.warns(UserWarning, match="left in place, it holds files this program did not write"):
        write_run(out, 2)
    assert sorted(p.name for p in staging.iterdir()) == ["mine.txt"]
    assert (out / LOCK_NAME).is_file()          # it still names the folder left, for the next writer
    (staging / "mine.txt").unlink()
    with pytest.warns(UserWarning, match="removed"):
        write_run(out, 2)
    assert not staging.exists() and not (out / LOCK_NAME).exists()


def test_a_store_refuses_a_file_that_is_not_of_a_runs_set(tmp_path):
    with ResultStore(tmp_path / "o", plots=False) as store:
        for bad in ("../x.txt", "notes.md", "sub/result.csv", ".wmr-set.json"):
            with pytest.raises(WmrCosimError, match="not a file of a run's set"):
                store.add_text(bad, "x")
