"""``open_zip_archive``: how the FMU check and the SSP reader open a zip archive they were handed.

The reference is :mod:`zipfile` itself: a sound archive yields what ``ZipFile.infolist()`` reads,
and the broken archives are made so that ``zipfile`` itself refuses them (checked here first), in
the two places it can: opening the archive (a central directory whose signature is overwritten)
and reading a member in the ``with`` body (a member whose data no longer matches its CRC-32).
Each refusal must be the caller's one-line error, through both callers.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from orchestrate.errors import WmrCosimError
from orchestrate.plant.safety import FMUSafetyError, check_fmu_archive, open_zip_archive
from orchestrate.ssp.read import SspError, read_ssp

DATA = b"0123456789abcdef" * 64


class Refused(WmrCosimError):
    pass


def fail(cause: str) -> Refused:
    return Refused(f"archive: {cause}")


def sound(path: Path) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("modelDescription.xml", DATA)
        zf.writestr("SystemStructure.ssd", DATA)
    return path


def bad_directory(path: Path) -> Path:
    """The first central-directory signature overwritten: ``zipfile.is_zipfile`` still finds the end
    record, ``ZipFile()`` raises BadZipFile."""
    raw = bytearray(sound(path).read_bytes())
    at = raw.index(b"PK\x01\x02")
    raw[at:at + 4] = b"XXXX"
    path.write_bytes(bytes(raw))
    return path


def bad_member(path: Path) -> Path:
    """One byte of each member's stored data changed: the archive opens, reading a member fails its CRC-32."""
    raw = bytearray(sound(path).read_bytes())
    at = raw.index(DATA)
    while at >= 0:
        raw[at] ^= 0xFF
        at = raw.find(DATA, at + len(DATA))
    path.write_bytes(bytes(raw))
    return path


def test_a_sound_archive_yields_the_central_directory_zipfile_reads(tmp_path):
    path = sound(tmp_path / "a.zip")
    with open_zip_archive(path, fail) as (zf, infos):
        assert zf.read("modelDescription.xml") == DATA
        got = [(i.filename, i.file_size, i.CRC) for i in infos]
    with zipfile.ZipFile(path) as ref:
        assert got == [(i.filename, i.file_size, i.CRC) for i in ref.infolist()]


def test_the_broken_archives_are_broken_for_zipfile_itself(tmp_path):
    assert zipfile.is_zipfile(bad_directory(tmp_path / "d.zip"))
    with pytest.raises(zipfile.BadZipFile):
        zipfile.ZipFile(tmp_path / "d.zip")
    with zipfile.ZipFile(bad_member(tmp_path / "m.zip")) as zf, pytest.raises(zipfile.BadZipFile):
        zf.read("modelDescription.xml")


@pytest.mark.parametrize("content, cause", [(b"", "not a zip archive"), (b"not a zip", "not a zip archive")])
def test_a_file_that_is_no_zip_archive_is_the_callers_not_zip(tmp_path, content, cause):
    path = tmp_path / "x.zip"
    path.write_bytes(content)
    with pytest.raises(Refused, match=f"^archive: {cause}$"):
        with open_zip_archive(path, fail):
            pytest.fail("the body must not run")
    with pytest.raises(Refused, match="^archive: not an SSP$"):
        with open_zip_archive(path, fail, "not an SSP"):
            pass


def test_a_corrupt_directory_is_one_line_when_opened(tmp_path):
    with pytest.raises(Refused, match=r"^archive: corrupt zip archive: .*central directory") as info:
        with open_zip_archive(bad_directory(tmp_path / "d.zip"), fail):
            pytest.fail("the body must not run")
    assert info.value.__cause__ is None and info.value.__suppress_context__


def test_a_corrupt_member_read_in_the_body_is_one_line(tmp_path):
    with pytest.raises(Refused, match=r"^archive: corrupt zip archive: Bad CRC-32"):
        with open_zip_archive(bad_member(tmp_path / "m.zip"), fail) as (zf, _):
            zf.read("modelDescription.xml")


def test_other_errors_of_the_body_pass_unchanged(tmp_path):
    with pytest.raises(KeyError):
        with open_zip_archive(sound(tmp_path / "a.zip"), fail) as (zf, _):
            zf.getinfo("absent")


@pytest.mark.parametrize("make", [bad_directory, bad_member], ids=["directory", "member"])
def test_both_callers_refuse_a_corrupt_archive_in_one_line(tmp_path, make):
    fmu = make(tmp_path / "x.fmu")
    with pytest.raises(FMUSafetyError) as info:
        check_fmu_archive(fmu)
    assert str(info.value).startswith(f"unsafe or unusable FMU {fmu}: ") and "\n" not in str(info.value)
    if make is bad_directory:   # a bad member is found by the model description's own read (its message)
        assert "corrupt zip archive" in str(info.value)
    ssp = make(tmp_path / "x.ssp")
    with pytest.raises(SspError, match=f"^{ssp}: corrupt zip archive: "):
        read_ssp(ssp)
