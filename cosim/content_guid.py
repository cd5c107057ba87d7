"""Content-derived GUIDs: an FMU whose GUID is a hash of its archive, so a change after the build shows.

The convention, used by this project's builder (:mod:`cosim_build`) and
checked by the master for FMUs whose ``generationTool`` starts with
:data:`TOOL`: the GUID is a version-5 UUID made of the first 16 bytes of the
SHA-256 over every member but ``modelDescription.xml`` and
:data:`GUID_MEMBER` (name, NUL, SHA-256 of the content, in name order),
followed by the modelDescription with ``guid=""``.
"""
from __future__ import annotations

import hashlib
import re
import uuid
from typing import Mapping

__all__ = ["GUID_MEMBER", "TOOL", "content_guid", "digest_guid", "is_content_guid_tool"]

TOOL = "cosim_build"
#: The FMU's own copy of its GUID, which its native layer compares with the host's at fmi2Instantiate.
GUID_MEMBER = "resources/guid.txt"


def digest_guid(files: Mapping[str, bytes], model_description_without_guid: bytes) -> str:
    """The GUID of the members ``files`` (without the modelDescription and :data:`GUID_MEMBER`)."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    digest.update(model_description_without_guid)
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def content_guid(members: Mapping[str, bytes]) -> str:
    """The GUID an FMU with these archive members (name -> bytes) must have."""
    files = {name: data for name, data in members.items() if name not in ("modelDescription.xml", GUID_MEMBER)}
    without_guid = re.sub(rb'\bguid="[^"]*"', b'guid=""', members["modelDescription.xml"], count=1)
    return digest_guid(files, without_guid)


def is_content_guid_tool(generation_tool) -> bool:
    """Whether a modelDescription's ``generationTool`` promises a content-derived GUID."""
    return bool(generation_tool) and generation_tool.split(" ", 1)[0] == TOOL
