"""Edited copies of the valid SSP and its FMUs for the tests of bad input: one thing changed, GUIDs recomputed."""
import io
import re
import zipfile

from cosim.content_guid import GUID_MEMBER, content_guid


def _members(path):
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def _write_zip(path, members):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return path


def _fmu_with(data: bytes, edit=None, drop=(), keep_guid=False) -> bytes:
    """An FMU's bytes with its modelDescription edited (the GUID recomputed unless ``keep_guid``)."""
    members = _members(io.BytesIO(data))
    for name in drop:
        members.pop(name)
    if edit is not None:
        members["modelDescription.xml"] = edit(members["modelDescription.xml"].decode()).encode()
    if not keep_guid:
        guid = content_guid(members)
        members["modelDescription.xml"] = re.sub(rb'\bguid="[^"]*"', f'guid="{guid}"'.encode(),
                                                 members["modelDescription.xml"], count=1)
        members[GUID_MEMBER] = guid.encode() + b"\n"
    buffer = io.BytesIO()
    _write_zip(buffer, members)
    return buffer.getvalue()


def _ssp_with(ssp_path, tmp_path, ssd=None, fmus=None, extra=None, drop=()):
    """A copy of the valid SSP: ``ssd`` edits the SSD text, ``fmus`` maps an FMU name to a bytes edit."""
    members = _members(ssp_path)
    if ssd is not None:
        members["SystemStructure.ssd"] = ssd(members["SystemStructure.ssd"].decode()).encode()
    for name, edit in (fmus or {}).items():
        members[f"resources/{name}.fmu"] = edit(members[f"resources/{name}.fmu"])
    for name in drop:
        members.pop(name)
    members.update(extra or {})
    return _write_zip(tmp_path / "case.ssp", members)


def _replace(old, new, count=1):
    def edit(text):
        assert old in text
        return text.replace(old, new, count)
    return edit
