"""check_fmu_archive: crafted unsafe or unusable FMU archives are refused before extraction.

Every archive is written with zipfile into tmp_path; each cause must produce its own
one-line FMUSafetyError naming the file and the cause.
"""

from __future__ import annotations

import stat
import struct
import warnings
import zipfile
from pathlib import Path

import fmpy
import pytest

from orchestrate.plant.safety import FMUSafetyError, check_fmu_archive
from orchestrate.plant.adapter import PlantError

SO = fmpy.sharedLibraryExtension


def md_xml(version: str = "3.0", me: bool = True, cs: bool = False, ident: str = "Robot") -> str:
    token = 'instantiationToken="{1}"' if version.startswith("3") else 'guid="{1}"'
    parts = [f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="{version}" modelName="Robot" {token}>']
    if version == "1.0":
        parts[0] = f'<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="1.0" modelName="Robot" modelIdentifier="{ident}" guid="{{1}}">'
    if me and version != "1.0":
        parts.append(f'  <ModelExchange modelIdentifier="{ident}"/>')
    if cs and version != "1.0":
        parts.append(f'  <CoSimulation modelIdentifier="{ident}"/>')
    parts.append("  <ModelVariables/>\n</fmiModelDescription>\n")
    return "\n".join(parts)


def binary_path(version: str, ident: str = "Robot") -> str:
    folder = fmpy.platform_tuple if version.startswith("3") else fmpy.platform
    return f"binaries/{folder}/{ident}{SO}"


def make_fmu(path: Path, entries: dict[str, bytes | str] | None = None, version: str = "3.0", **md) -> Path:
    """A minimal, valid-looking FMU (modelDescription + this machine's binary) plus ``entries``."""
    files: dict[str, bytes | str] = {"modelDescription.xml": md_xml(version, **md), binary_path(version): b"\x7fELF fake"}
    files.update(entries or {})
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in files.items():
            if data is None:
                continue
            zf.writestr(name, data)
    return path


def refused(path: Path, **kwargs) -> str:
    with pytest.raises(FMUSafetyError) as info:
        check_fmu_archive(path, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert str(path) in msg, msg
    return msg


# -- accepted ---------------------------------------------------------------------------------

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_minimal_fmu_is_accepted(tmp_path, version):
    fmu = make_fmu(tmp_path / "ok.fmu", version=version, cs=True)
    info = check_fmu_archive(fmu)
    assert info.fmi_version == version and info.interface_type == "ME"
    assert info.binary == binary_path(version)
    assert check_fmu_archive(fmu, interface_type="CS").interface_type == "CS"


def test_error_class_is_a_plant_error():
    assert issubclass(FMUSafetyError, PlantError)


# -- the zip container --------------------------------------------------------------------------

def test_not_a_zip(tmp_path):
    p = tmp_path / "text.fmu"
    p.write_text("not a zip")
    assert "not a zip archive" in refused(p)


def test_missing_file(tmp_path):
    with pytest.raises(FMUSafetyError, match="not found"):
        check_fmu_archive(tmp_path / "nothing.fmu")


def test_corrupt_member_is_refused(tmp_path):
    p = tmp_path / "crc.fmu"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("modelDescription.xml", md_xml())
        zf.writestr(binary_path("3.0"), b"x")
    raw = bytearray(p.read_bytes())
    i = raw.index(b"<fmiModelDescription")
    raw[i + 1] ^= 0x20  # flip a byte inside the stored XML: the CRC no longer matches
    p.write_bytes(bytes(raw))
    assert "modelDescription.xml cannot be read" in refused(p)


@pytest.mark.parametrize("name, cause", [
    ("../evil.so", "'..' path component"),
    ("resources/../../evil.so", "'..' path component"),
    ("binaries\\..\\..\\evil.dll", "'..' path component"),
    ("/etc/evil", "absolute path"),
    ("\\windows\\evil", "absolute path"),
    ("C:/evil", "absolute path"),
])
def test_escaping_paths(tmp_path, name, cause):
    msg = refused(make_fmu(tmp_path / "escape.fmu", {name: b"boom"}))
    assert cause in msg and name[:20] in msg


def test_symlink_entry(tmp_path):
    p = make_fmu(tmp_path / "link.fmu")
    with zipfile.ZipFile(p, "a") as zf:
        info = zipfile.ZipInfo("resources/link")
        info.create_system = 3
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, "/etc/passwd")
    assert "symbolic link" in refused(p)


def test_device_entry(tmp_path):
    p = make_fmu(tmp_path / "fifo.fmu")
    with zipfile.ZipFile(p, "a") as zf:
        info = zipfile.ZipInfo("resources/fifo")
        info.create_system = 3
        info.external_attr = (stat.S_IFIFO | 0o644) << 16
        zf.writestr(info, "")
    assert "not a regular file" in refused(p)


def test_encrypted_entry(tmp_path):
    p = make_fmu(tmp_path / "enc.fmu", {"resources/secret.bin": b"x" * 10})
    raw = bytearray(p.read_bytes())
    last = raw.rindex(b"PK\x01\x02")  # central-directory record of the last entry
    raw[last + 8] |= 0x1  # general-purpose flag bit 0: encrypted
    p.write_bytes(bytes(raw))
    assert "'resources/secret.bin' is encrypted" in refused(p)


def test_duplicate_entry(tmp_path):
    p = make_fmu(tmp_path / "dup.fmu")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns about the duplicate name we want
        with zipfile.ZipFile(p, "a") as zf:
            zf.writestr("modelDescription.xml", md_xml(version="2.0"))
    assert "appears twice" in refused(p)


def test_total_size_bound(tmp_path):
    p = make_fmu(tmp_path / "big.fmu", {"resources/data.bin": bytes(range(256)) * 8})  # 2048 bytes
    assert "unpacks to more than 1500 bytes" in refused(p, max_unpacked_bytes=1500)
    check_fmu_archive(p, max_unpacked_bytes=10_000)


def test_compression_ratio_bound(tmp_path):
    # 4 MiB of zeros deflate to ~4 kB: ratio ~1000:1, above the default bound of 200:1.
    p = make_fmu(tmp_path / "bomb.fmu", {"resources/zeros.bin": bytes(4 * 2**20)})
    assert "zip bomb" in refused(p) and "resources/zeros.bin" in refused(p)
    check_fmu_archive(p, max_compression_ratio=5000)


def test_overlapping_entries(tmp_path):
    """Two central-directory entries pointing at the same local data: the non-recursive zip bomb."""
    p = tmp_path / "overlap.fmu"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("modelDescription.xml", md_xml())
        zf.writestr(binary_path("3.0"), b"x")
        zf.writestr("resources/a.bin", b"y" * 100)
        zf.writestr("resources/b.bin", b"z" * 100)
    raw = bytearray(p.read_bytes())
    central = [i for i in range(len(raw)) if raw[i:i + 4] == b"PK\x01\x02"]
    a_offset = struct.unpack_from("<I", raw, central[2] + 42)[0]
    struct.pack_into("<I", raw, central[3] + 42, a_offset)  # b.bin now starts where a.bin starts
    p.write_bytes(bytes(raw))
    assert "overlap" in refused(p)


# -- modelDescription.xml ------------------------------------------------------------------------

def test_missing_model_description(tmp_path):
    p = tmp_path / "nomd.fmu"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr(binary_path("3.0"), b"x")
        zf.writestr("sub/modelDescription.xml", md_xml())
    assert "no modelDescription.xml at the archive root" in refused(p)


def test_fmi1_is_refused(tmp_path):
    msg = refused(make_fmu(tmp_path / "fmi1.fmu", version="1.0"))
    assert "FMI version 1.0 is not supported (need 2.0 or 3.0)" in msg


def test_no_interface_element(tmp_path):
    assert "neither ModelExchange nor CoSimulation" in refused(make_fmu(tmp_path / "none.fmu", me=False, cs=False))


def test_requested_interface_missing(tmp_path):
    msg = refused(make_fmu(tmp_path / "me_only.fmu"), interface_type="CS")
    assert "no CoSimulation interface (has ModelExchange)" in msg


def test_entities_are_refused(tmp_path):
    xml = '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY a "aaaaaaaaaa">]>\n' + md_xml().split("\n", 1)[1]
    assert "DTD or XML entities" in refused(make_fmu(tmp_path / "dtd.fmu", {"modelDescription.xml": xml}))


def test_malformed_xml(tmp_path):
    msg = refused(make_fmu(tmp_path / "bad.fmu", {"modelDescription.xml": "<fmiModelDescription fmiVersion='3.0'"}))
    assert "not well-formed XML" in msg


def test_wrong_root_element(tmp_path):
    assert "root element <model>" in refused(make_fmu(tmp_path / "root.fmu", {"modelDescription.xml": "<model/>"}))


# -- the binary ---------------------------------------------------------------------------------

def test_fmi3_binary_missing(tmp_path):
    p = make_fmu(tmp_path / "win.fmu", {binary_path("3.0"): None, "binaries/x86_64-windows/Robot.dll": b"MZ"})
    msg = refused(p)
    assert f"no binary for this machine: {binary_path('3.0')} is missing (has binaries for: x86_64-windows)" in msg


def test_fmi2_binary_in_fmi3_folder_is_missing(tmp_path):
    """FMI 2 uses fmpy.platform folders (linux64), FMI 3 platform tuples (x86_64-linux)."""
    p = make_fmu(tmp_path / "mixed.fmu", {binary_path("2.0"): None, binary_path("3.0"): b"x"}, version="2.0")
    assert f"{binary_path('2.0')} is missing" in refused(p)


def test_no_binaries_at_all(tmp_path):
    p = make_fmu(tmp_path / "src.fmu", {binary_path("3.0"): None, "sources/model.c": "int x;"})
    assert "has no binaries" in refused(p)
    assert check_fmu_archive(p, require_binary=False).binary is None


def test_total_size_bound_is_on_the_sum_of_the_entries(tmp_path):
    """Three entries of 700 bytes, each below a 1500-byte bound, 2100 bytes together: refused.
    (A bound applied per entry would accept this archive.)"""
    p = make_fmu(tmp_path / "many.fmu", {f"resources/part{i}.bin": bytes(range(100)) * 7 for i in range(3)})
    assert "unpacks to more than 1500 bytes" in refused(p, max_unpacked_bytes=1500)
    check_fmu_archive(p, max_unpacked_bytes=2500)


def test_doctype_without_entities_is_refused(tmp_path):
    xml = '<?xml version="1.0"?>\n<!DOCTYPE fmiModelDescription>\n' + md_xml().split("\n", 1)[1]
    assert "DTD or XML entities" in refused(make_fmu(tmp_path / "doctype.fmu", {"modelDescription.xml": xml}))


@pytest.mark.parametrize("codec", ["utf-16", "utf-16-be"])
def test_entities_in_utf16_are_refused(tmp_path, codec):
    """The check parses the XML (expat reads the encoding from the byte-order mark / declaration):
    an entity in a UTF-16 document (little- or big-endian) is no `<!ENTITY` byte string, and is still refused."""
    body = md_xml().split("\n", 1)[1].replace('modelName="Robot"', 'modelName="&a;"')
    xml = '\ufeff<?xml version="1.0" encoding="UTF-16"?>\n<!DOCTYPE x [<!ENTITY a "Robot">]>\n' + body
    data = xml.encode(codec) if codec != "utf-16" else xml[1:].encode(codec)   # "utf-16" writes its own BOM
    assert b"<!ENTITY" not in data and b"<!DOCTYPE" not in data
    assert "DTD or XML entities" in refused(make_fmu(tmp_path / "u16.fmu", {"modelDescription.xml": data}))


def test_utf16_without_a_dtd_is_accepted(tmp_path):
    xml = md_xml().replace('encoding="UTF-8"', 'encoding="UTF-16"').encode("utf-16")
    info = check_fmu_archive(make_fmu(tmp_path / "u16ok.fmu", {"modelDescription.xml": xml}))
    assert info.fmi_version == "3.0"
