"""Nothing outside what a command writes is deleted, truncated or replaced (issue 26's cases through
the command line): model names that are paths, planted ``summary.json`` lists and lock links,
output files that are devices, FIFOs or links.

The devices are private nodes made here with ``mknod`` (the major/minor numbers of ``/dev/null`` and
``/dev/full``), so a guard that failed would replace a node in the test's folder, never the
machine's own ``/dev`` entries.
"""

from __future__ import annotations

import json
import os
import stat
import threading
from pathlib import Path

import pytest

from orchestrate.cli import main
from orchestrate.compiler.frontend import ModelicaBuildError
from orchestrate.compiler.pipeline import build_all, check_model_name, library_models

USER_LIB = Path(__file__).resolve().parents[1] / "studies" / "data" / "UserLib"


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


# -- model names ------------------------------------------------------------------------------------

@pytest.fixture()
def victim(tmp_path) -> Path:
    assert "." not in str(tmp_path), "the test's folder must have no dot (the name is split at dots)"
    v = tmp_path / "victim.json"
    v.write_text("precious")
    return v


def test_build_with_a_model_name_that_is_a_path_touches_no_file(tmp_path, capsys, victim):
    """Before: the build record's path ``out/.build/<last component>.json`` was unlinked before the
    model was looked up, so ``MyLib./abs/victim`` deleted ``/abs/victim.json``."""
    out = tmp_path / "fmus"
    assert main(["build", "--library", str(USER_LIB), "--model", f"UserLib.{tmp_path}/victim", "--out", str(out)]) == 2
    assert "is not a Modelica class name" in one_line(capsys)
    assert victim.read_text() == "precious" and not out.exists()


def test_compare_with_a_model_name_that_is_a_path_touches_no_file(tmp_path, capsys, victim):
    out = tmp_path / "cmp"
    assert main(["compare", "--toolchain", "rumoca", "--library", str(USER_LIB), "--model",
                 f"UserLib.{tmp_path}/victim", "--out", str(out)]) == 2
    assert "is not a Modelica class name" in one_line(capsys)
    assert victim.read_text() == "precious" and not out.exists()


def test_build_all_refuses_a_short_name_that_is_a_path(tmp_path, victim):
    with pytest.raises(ModelicaBuildError, match="is not a Modelica identifier"):
        build_all(USER_LIB.parent, tmp_path / "fmus", models={f"{tmp_path}/victim": "UserLib.SlipUnicycle"})
    assert victim.read_text() == "precious" and not (tmp_path / "fmus").exists()


@pytest.mark.parametrize("name", ["UserLib.", ".UserLib", "UserLib..X", "UserLib.X-Y", "UserLib.'q'", "UserLib.X/../Y",
                                  "UserLib.1X", "UserLib.X Y", "UserLib.Ẋ", "", "UserLib.X\x00", None, 3])
def test_what_is_not_a_modelica_class_name_is_refused(name):
    with pytest.raises(ModelicaBuildError, match="is not a Modelica class name"):
        check_model_name(name)


def test_library_models_checks_the_names_before_it_looks_at_the_library(tmp_path):
    with pytest.raises(ModelicaBuildError, match="is not a Modelica class name"):
        library_models(tmp_path / "missing", [f"UserLib.{tmp_path}/victim"])


@pytest.mark.parametrize("name", ["UserLib", "UserLib.SlipUnicycle", "_a.b_1.C2", "WMR.Plants.Kinematic"])
def test_modelica_class_names_pass(name):
    assert check_model_name(name) == name


# -- run --out --------------------------------------------------------------------------------------

def test_run_into_a_folder_with_a_planted_summary_removes_nothing(built_fmus, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "--out", str(out), "--stop-time", "1", "--no-plots", "--quiet"]) == 0
    (tmp_path / "notes.md").write_text("beside the folder")
    s = json.loads((out / "summary.json").read_text())
    (out / "summary.json").write_text(json.dumps(s | {"files": ["../notes.md", "result.csv"]}))
    capsys.readouterr()
    assert main(["run", "--out", str(out), "--stop-time", "1", "--no-plots", "--quiet"]) == 2
    assert "summary.json" in one_line(capsys)
    assert (tmp_path / "notes.md").read_text() == "beside the folder" and (out / "result.csv").is_file()


def test_run_with_a_planted_lock_link_leaves_its_target_whole(built_fmus, tmp_path, capsys):
    """Before: the lock was opened without O_NOFOLLOW, so the link's target was truncated and the
    lock record written into it."""
    out = tmp_path / "o"
    out.mkdir()
    target = tmp_path / "precious.txt"
    target.write_text("not a lock")
    (out / ".wmr-lock").symlink_to(target)
    assert main(["run", "--out", str(out), "--stop-time", "1", "--no-plots", "--quiet"]) == 2
    assert ".wmr-lock is a symbolic link" in one_line(capsys)
    assert target.read_text() == "not a lock"


# -- simulate --output-file -------------------------------------------------------------------------

@pytest.fixture()
def fmu(built_fmus) -> str:
    return str(built_fmus["Kinematic"]["ME3"])


def _device(path: Path, minor: int) -> os.stat_result:
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except PermissionError:
        pytest.skip("mknod needs root")
    return os.lstat(path)


def test_simulate_writes_through_a_null_device_and_keeps_it(fmu, tmp_path, capsys):
    """A private node with /dev/null's numbers: written through, still the same character device
    (before: the rename replaced ``/dev/full`` itself with a regular file)."""
    null = tmp_path / "null"
    before = _device(null, 3)
    assert main(["simulate", fmu, "--stop-time", "1", "--output-file", str(null), "--no-plots"]) == 0
    after = os.lstat(null)
    assert stat.S_ISCHR(after.st_mode) and (after.st_ino, after.st_rdev) == (before.st_ino, before.st_rdev)
    assert f"{null}: 501 rows" in capsys.readouterr().err


def test_simulate_into_a_full_device_is_one_line_and_keeps_it(fmu, tmp_path, capsys):
    full = tmp_path / "full"
    before = _device(full, 7)
    assert main(["simulate", fmu, "--stop-time", "1", "--output-file", str(full), "--no-plots"]) == 2
    assert "No space left on device" in one_line(capsys)
    after = os.lstat(full)
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_simulate_writes_through_a_fifo(fmu, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = {}
    reader = threading.Thread(target=lambda: got.setdefault("data", fifo.read_bytes()), daemon=True)
    reader.start()
    assert main(["simulate", fmu, "--stop-time", "1", "--output-file", str(fifo), "--no-plots"]) == 0
    reader.join(30)
    lines = got["data"].decode().splitlines()
    assert lines[0] == "time,x,y,theta,v,omega" and len(lines) == 502
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_simulate_follows_a_link_and_keeps_it(fmu, tmp_path):
    target = tmp_path / "data" / "t.csv"
    target.parent.mkdir()
    target.write_text("old\n")
    link = tmp_path / "l.csv"
    link.symlink_to(target)
    assert main(["simulate", fmu, "--stop-time", "1", "--output-file", str(link), "--no-plots"]) == 0
    assert os.path.islink(link) and os.readlink(link) == str(target)
    assert target.read_text().startswith("time,x,y,theta,v,omega\n")
    assert sorted(p.name for p in target.parent.iterdir()) == ["t.csv"]       # no temporary left


@pytest.mark.parametrize("what", ["dangling", "folder", "socket"])
def test_simulate_refuses_an_output_file_it_cannot_write_before_the_run(fmu, tmp_path, capsys, what):
    path = tmp_path / "o.csv"
    if what == "dangling":
        path.symlink_to(tmp_path / "nowhere")
    elif what == "folder":
        path.mkdir()
    else:
        import socket

        s = socket.socket(socket.AF_UNIX)
        s.bind(str(path))
        s.close()
    before = os.lstat(path)
    assert main(["simulate", fmu, "--stop-time", "1", "--output-file", str(path), "--no-plots"]) == 2
    assert str(path) in one_line(capsys)
    after = os.lstat(path)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)


def test_simulate_out_folder_with_a_planted_plot_link_is_refused_and_the_target_kept(fmu, tmp_path, capsys):
    out = tmp_path / "sim"
    out.mkdir()
    target = tmp_path / "mine.png"
    target.write_bytes(b"the user's picture")
    (out / "outputs.png").symlink_to(target)
    assert main(["simulate", fmu, "--stop-time", "1", "--out", str(out)]) == 2
    assert "outputs.png" in one_line(capsys)
    assert target.read_bytes() == b"the user's picture" and os.path.islink(out / "outputs.png")
    assert not (out / "result.csv").exists()


def test_simulate_out_folder_is_one_set(fmu, tmp_path):
    """With plots, then without: the second set has no outputs.png of the first."""
    out = tmp_path / "sim"
    assert main(["simulate", fmu, "--stop-time", "1", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".wmr-set.json", "outputs.png", "result.csv"]
    assert main(["simulate", fmu, "--stop-time", "2", "--out", str(out), "--no-plots"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".wmr-set.json", "result.csv"]
    assert len((out / "result.csv").read_text().splitlines()) == 502


# -- the atomic writers at a name the project chose -------------------------------------------------

@pytest.mark.parametrize("what", ["link", "fifo", "folder", "device"])
@pytest.mark.parametrize("writer", ["text", "file"])
def test_the_atomic_writers_never_replace_what_is_not_a_regular_file(tmp_path, what, writer):
    """A study's report name holding a link, a FIFO (not opened: no wait for a reader), a folder or a
    device: refused in one line, the entry and a link's target unchanged, no temporary left."""
    from orchestrate.textfile import OutputFileError, atomic_write_file, atomic_write_text

    path = tmp_path / "report.md"
    target = tmp_path / "target.txt"
    target.write_text("the user's")
    if what == "link":
        path.symlink_to(target)
    elif what == "fifo":
        os.mkfifo(path)
    elif what == "folder":
        path.mkdir()
    else:
        _device(path, 3)
    before = os.lstat(path)
    with pytest.raises(OutputFileError) as err:
        if writer == "text":
            atomic_write_text(path, "# new\n")
        else:
            atomic_write_file(path, lambda tmp: tmp.write_bytes(b"new"))
    assert len(str(err.value).splitlines()) == 1 and "not replaced" in str(err.value)
    after = os.lstat(path)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode) and target.read_text() == "the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md", "target.txt"]
