"""``textfile.atomic_write_file``: the one temp + rename writer for binary results (the studies' and
``simulate``'s PNGs). Reference: the file system itself -- what is on disk after a writer that fails
half-way, and the permission bits a reader of a shared results folder needs."""

from __future__ import annotations

import stat

import pytest

from orchestrate.textfile import atomic_write_file


def test_a_failing_writer_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "plot.png"
    path.write_bytes(b"old")

    def half(tmp):
        assert tmp.suffix == ".png" and tmp.parent == tmp_path and tmp != path   # the format follows the suffix
        tmp.write_bytes(b"ha")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        atomic_write_file(path, half)
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["plot.png"]


def test_a_complete_write_replaces_the_file_readable_by_all(tmp_path):
    path = tmp_path / "sub" / "plot.png"
    assert atomic_write_file(path, lambda tmp: tmp.write_bytes(b"new")) == path
    assert path.read_bytes() == b"new" and sorted(p.name for p in path.parent.iterdir()) == ["plot.png"]
    assert stat.S_IMODE(path.stat().st_mode) == 0o644        # mkstemp alone leaves 0600
