"""Read an OpenEXR file's header attributes in the tests (the standard library only: bpy has no
reader of EXR headers)."""

from pathlib import Path

#: OpenEXR's compression attribute values (the header's byte) by name
EXR_CODES = {0: "NONE", 1: "RLE", 2: "ZIPS", 3: "ZIP", 4: "PIZ"}


def exr_compression(path) -> str:
    """The compression named in an EXR file's header (attributes: name, type, size, value)."""
    data = Path(path).read_bytes()
    assert data[:4] == b"\x76\x2f\x31\x01", f"{path}: not an OpenEXR file"
    at = 8
    while data[at] != 0:
        name_end = data.index(b"\0", at)
        type_end = data.index(b"\0", name_end + 1)
        size = int.from_bytes(data[type_end + 1:type_end + 5], "little")
        if data[at:name_end] == b"compression":
            return EXR_CODES.get(data[type_end + 5], str(data[type_end + 5]))
        at = type_end + 5 + size
    raise AssertionError(f"{path}: no compression attribute")
