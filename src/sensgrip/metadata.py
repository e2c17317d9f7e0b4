"""Metadata as plain JSON: what a log stores and what a command profile describes itself with.

:class:`sensgrip.io.Log` and :class:`sensgrip.commands.CommandProfile` both keep their
metadata as plain JSON values, normalised the same way (one JSON round trip), so what they hold
is exactly what every file reader returns for it.  The function lives in this leaf module
because both the log (level 1, :mod:`sensgrip.io`) and the command profile (level 1,
:mod:`sensgrip.commands`) need it and neither may import the other.

Truth in the metadata
---------------------
What a simulated log knows and a rig could not (the twin's effective disk diameter, the sizes
of its imperfections, the stage's mass and damping, the kinetostatic onsets of its load table,
the per-run placement and temperature) lives under ONE key, :data:`TRUTH_KEY` (``"truth"``),
fenced off like the ``true_*`` channels.  A log's metadata is a :class:`LogMetadata`: reading
``metadata["truth"]`` (or ``.get("truth")``) raises :class:`~sensgrip.errors.ProtectedChannelError`,
and iterating it, ``dict(metadata)``, ``len`` and ``in`` see only what a rig records, so an
estimator cannot read truth by accident.  Benchmarks and tests read it through
:meth:`LogMetadata.ground_truth` (:meth:`sensgrip.io.Log.ground_truth_metadata`); writers and
copies that must keep it use :meth:`LogMetadata.with_truth`.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from sensgrip.errors import LogFormatError, ProtectedChannelError

__all__ = ["TRUTH_KEY", "LogMetadata", "normalise_metadata"]

#: the one metadata key holding ground truth (what a rig could not know)
TRUTH_KEY = "truth"

# Well-known metadata keys and the JSON types they must have; anything else is free-form.
_METADATA_TYPES: Mapping[str, tuple[type, ...]] = MappingProxyType(
    {
        "design": (str, dict),
        "disk": (str, dict),
        "protocol": (str, dict),
        "seed": (int, type(None)),
        "versions": (dict,),
        TRUTH_KEY: (dict,),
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

        A :class:`LogMetadata` is taken whole, its truth included.

    Raises
    ------
    LogFormatError
        If a key is not a string, a value is not JSON-able or not finite, or a well-known key
        (``design``, ``disk``, ``protocol``, ``seed``, ``versions``, ``truth``) has the wrong type.
    """
    if isinstance(metadata, LogMetadata):
        return metadata.with_truth()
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


class LogMetadata(Mapping[str, object]):
    """A log's metadata: read-only plain JSON with its :data:`TRUTH_KEY` entry fenced off.

    Parameters
    ----------
    metadata : Mapping[str, object]
        Metadata as accepted by :func:`normalise_metadata` (another ``LogMetadata`` included).

    Notes
    -----
    The mapping shows what a rig records: iteration, ``len``, ``in`` and ``dict(metadata)``
    leave the truth out, and ``metadata["truth"]`` / ``metadata.get("truth")`` raise
    :class:`~sensgrip.errors.ProtectedChannelError` (module notes).  Equality compares the whole
    content, truth included.  Nested values are the stored dicts and lists themselves: copy
    before changing them (:meth:`with_truth` returns a deep copy).
    """

    __slots__ = ("_data",)

    def __init__(self, metadata: Mapping[str, object] | None = None) -> None:
        self._data: dict[str, Any] = normalise_metadata({} if metadata is None else metadata)

    def __getitem__(self, key: str) -> Any:
        if key == TRUTH_KEY:
            raise ProtectedChannelError(
                f"metadata[{TRUTH_KEY!r}] is ground truth (what the twin knows and a rig could not); estimators "
                "may not read it (benchmarks and tests use Log.ground_truth_metadata())"
            )
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return (k for k in self._data if k != TRUTH_KEY)

    def __len__(self) -> int:
        return len(self._data) - (TRUTH_KEY in self._data)

    def __contains__(self, key: object) -> bool:
        return key != TRUTH_KEY and key in self._data

    def __eq__(self, other: object) -> bool:
        if isinstance(other, LogMetadata):
            return self._data == other._data
        if isinstance(other, Mapping):
            return self._data == dict(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # holds dicts: not hashable

    def __reduce__(self) -> tuple[type, tuple[dict[str, Any]]]:
        return (LogMetadata, (self._data,))

    def __repr__(self) -> str:
        shown = {k: self._data[k] for k in self}
        return f"LogMetadata({shown!r}{', truth=<fenced>' if self.has_truth else ''})"

    @property
    def has_truth(self) -> bool:
        """Whether the metadata holds a truth entry."""
        return TRUTH_KEY in self._data

    def ground_truth(self) -> dict[str, Any]:
        """The truth entry as a deep copy; for benchmarks and tests only.

        Raises
        ------
        LogFormatError
            If the metadata holds no truth (a rig's log, or one stripped by ``Log.measured``).
        """
        if not self.has_truth:
            raise LogFormatError(
                f"the log's metadata holds no {TRUTH_KEY!r} entry (only a twin log does; Log.measured() drops it); "
                f"it holds {sorted(self)}"
            )
        return copy.deepcopy(self._data[TRUTH_KEY])

    def with_truth(self) -> dict[str, Any]:
        """Everything, truth included, as a deep plain copy (for writers and for copies of a log)."""
        return copy.deepcopy(self._data)
