"""Metadata as plain JSON: what a log stores and what a command profile describes itself with.

:class:`sensgrip.io.Log` and :class:`sensgrip.commands.CommandProfile` both keep their
metadata as plain JSON values, normalised the same way (one JSON round trip), so what they hold
is exactly what every file reader returns for it.  The function lives in this leaf module
because both the log (level 1, :mod:`sensgrip.io`) and the command profile (level 1,
:mod:`sensgrip.commands`) need it and neither may import the other.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from sensgrip.errors import LogFormatError

__all__ = ["normalise_metadata"]

# Well-known metadata keys and the JSON types they must have; anything else is free-form.
_METADATA_TYPES: Mapping[str, tuple[type, ...]] = MappingProxyType(
    {
        "design": (str, dict),
        "disk": (str, dict),
        "protocol": (str, dict),
        "seed": (int, type(None)),
        "versions": (dict,),
    }
)


def _json_default(value: object) -> object:
    # numpy scalars (a seed drawn from an rng, a float from a computation) are JSON numbers
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def normalise_metadata(metadata: Mapping[str, object]) -> dict[str, object]:
    """Return ``metadata`` as plain JSON values (what a file round trip gives back).

    Parameters
    ----------
    metadata : Mapping[str, object]
        Keys are strings; values are JSON-able (str, int, float, bool, None, lists, dicts;
        numpy scalars are accepted and become Python numbers).

    Raises
    ------
    LogFormatError
        If a key is not a string, a value is not JSON-able or not finite, or a well-known key
        (``design``, ``disk``, ``protocol``, ``seed``, ``versions``) has the wrong type.
    """
    if not isinstance(metadata, Mapping):
        raise LogFormatError(f"metadata must be a mapping, got {type(metadata).__name__}")
    for key, value in metadata.items():
        if not isinstance(key, str):
            raise LogFormatError(f"metadata keys must be strings, got {key!r}")
        try:
            json.dumps(value, allow_nan=False, default=_json_default)
        except (TypeError, ValueError) as exc:
            raise LogFormatError(f"metadata[{key!r}] = {value!r} is not a finite JSON value: {exc}") from exc
    # one JSON round trip: tuples become lists, numpy scalars numbers, so what a Log holds is
    # exactly what every reader returns for it
    plain = json.loads(json.dumps(dict(metadata), allow_nan=False, default=_json_default))
    for key, types in _METADATA_TYPES.items():
        if key in plain:
            value = plain[key]
            # bool is an int subclass, but a boolean seed is a mistake
            if not isinstance(value, types) or (key == "seed" and isinstance(value, bool)):
                expected = " or ".join("null" if t is type(None) else t.__name__ for t in types)
                raise LogFormatError(f"metadata[{key!r}] must be {expected}, got {value!r}")
    versions = plain.get("versions", {})
    for package, ver in versions.items():
        if not isinstance(ver, str):
            raise LogFormatError(f"metadata['versions'][{package!r}] must be a version string, got {ver!r}")
    return plain
