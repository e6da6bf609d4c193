"""``orchestrate.textfile.atomic_write_text``: the one writer every study, the compiler and the CLI use
for their small text files. The reference is what a reader of the folder can see: the old content or
the new, never half of it, and no temporary file left behind."""

from __future__ import annotations

import csv
import stat

import pytest

from orchestrate.textfile import atomic_write_text


def test_text_and_a_writer_function_give_the_file_and_its_mode(tmp_path):
    p = atomic_write_text(tmp_path / "sub" / "a.md", "# title\n")
    assert p.read_text() == "# title\n" and stat.S_IMODE(p.stat().st_mode) == 0o644
    q = atomic_write_text(tmp_path / "t.csv", lambda f: csv.writer(f).writerows([["x", 1], ["y", 2]]))
    assert q.read_bytes() == b"x,1\r\ny,2\r\n"          # csv's own line ends, not translated twice


def test_a_failure_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    p = atomic_write_text(tmp_path / "r.csv", "old\n")

    def broken(f):
        f.write("half a ro")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):       # the content fails before any file exists
        atomic_write_text(p, broken)

    def full_disk(src, dst):                                   # the temporary is written, the rename fails
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("orchestrate.textfile.os.replace", full_disk)
    with pytest.raises(OSError, match="No space left"):
        atomic_write_text(p, "new\n")
    assert p.read_text() == "old\n" and sorted(x.name for x in tmp_path.iterdir()) == ["r.csv"]
