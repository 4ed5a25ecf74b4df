"""The parameter registry shared by every firmware module, the MAVLink
parameter protocol and the parameter store.  Names are ``GROUP_THING``, upper case,
at most 16 characters (the MAVLink ``param_id`` length), as PX4 and ArduPilot name theirs.

* :class:`ParamDef` declares one parameter once, with its metadata; it is
  validated when constructed (so a bad table fails at import).
* :class:`ParamRegistry` holds the values.  ``set`` validates type and range
  and returns a :class:`SetResult` instead of raising, so GCS input can
  never crash the firmware.  Hot paths read ``registry.handle(NAME).value``.
* ``registry.version`` increments on every successful ``set``; a module
  shell caches it and re-reads its handles at the start of its task when it
  changed (PX4 style, no callbacks).
* The MAVLink ``param_index`` is the position in the name-sorted list; it is
  fixed once the registry is built.
* Persistence is by name (``fcsim.params/1`` JSON), so adding or removing
  parameters never shifts stored values (AeroQuad's EEPROM did: its fields sit at
  struct offsets, ``t_NVR_Data`` in ``AeroQuad/AeroQuad.h`` of v3.2, and a version change
  reloads every default).
* REAL32 values are stored rounded to float32: exactly what PARAM_VALUE
  carries, so a GCS echo compares equal.
"""
from __future__ import annotations

import json
import math
import numbers
import re
import struct
from dataclasses import dataclass
from enum import Enum, IntEnum
from typing import Iterable, Iterator, Mapping

from firmware_model.hal import ParamStorage

SCHEMA = "fcsim.params/1"
SCHEMA_VERSION = 1
META_SCHEMA = "fcsim.param_meta/1"
NAME_MAX_LEN = 16  # MAVLink param_id is char[16]

_NAME_RE = re.compile(r"^[A-Z][A-Z0-9]*_[A-Z0-9_]*[A-Z0-9]$")
_GROUP_RE = re.compile(r"^[A-Z][A-Z0-9]*$")
_F32 = struct.Struct("<f")


class ParamType(IntEnum):
    """Storage type; the values are MAVLink ``MAV_PARAM_TYPE``."""

    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    UINT32 = 5
    INT32 = 6
    REAL32 = 9


_INT_RANGE: dict[ParamType, tuple[int, int]] = {
    ParamType.UINT8: (0, 2**8 - 1), ParamType.INT8: (-2**7, 2**7 - 1),
    ParamType.UINT16: (0, 2**16 - 1), ParamType.INT16: (-2**15, 2**15 - 1),
    ParamType.UINT32: (0, 2**32 - 1), ParamType.INT32: (-2**31, 2**31 - 1),
}


class SetResult(Enum):
    """Outcome of :meth:`ParamRegistry.set` (MAVSDK ``ParamResult`` style)."""

    OK = "ok"
    UNKNOWN = "unknown parameter"
    OUT_OF_RANGE = "value out of range"
    NOT_FINITE = "value is NaN or infinite"
    WRONG_TYPE = "value has the wrong type"
    READ_ONLY = "parameter is read-only"


class ParamStoreError(ValueError):
    """A stored parameter blob that cannot be used at all (corrupt, foreign)."""


def _f32(x: float) -> float:
    return _F32.unpack(_F32.pack(x))[0]


def _coerce(ptype: ParamType, value: object, lo: float, hi: float) -> tuple[SetResult, float | int]:
    """Validate ``value`` for a parameter; returns ``(result, stored_value)``."""
    # numbers.Real also admits numpy scalars; bool is an int but never a value here
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return SetResult.WRONG_TYPE, 0
    value = int(value) if isinstance(value, numbers.Integral) else float(value)
    if not math.isfinite(value):
        return SetResult.NOT_FINITE, 0
    if ptype is ParamType.REAL32:
        try:
            v = _f32(float(value))
        except OverflowError:
            return SetResult.OUT_OF_RANGE, 0
        # compare in float32 so a GCS sending float32(max) is accepted
        if not _f32(lo) <= v <= _f32(hi):
            return SetResult.OUT_OF_RANGE, 0
        return SetResult.OK, v
    if isinstance(value, float) and not value.is_integer():
        return SetResult.WRONG_TYPE, 0
    iv = int(value)
    if not lo <= iv <= hi:
        return SetResult.OUT_OF_RANGE, 0
    return SetResult.OK, iv


@dataclass(frozen=True, slots=True)
class ParamDef:
    """Declaration of one parameter.

    ``name`` is ``GROUP_THING`` (uppercase, digits, underscores, starting
    with ``group + "_"``, ≤ 16 characters).  ``default``/``min``/``max`` are
    finite, integral for integer types and inside the type's range, with
    ``min <= default <= max``.  ``unit`` is SI-style ("rad/s", "us", "" for
    gains); ``description`` is one GCS line citing its source.
    ``reboot_required``: only read at start-up.  ``read_only``: visible, but
    ``set`` refuses it and it is never loaded from storage.  A violated rule
    raises ``ValueError`` naming the parameter and the rule.
    """

    name: str
    type: ParamType
    default: float
    min: float
    max: float
    unit: str
    description: str
    group: str
    reboot_required: bool = False
    read_only: bool = False
    #: a REAL32 that only takes whole numbers (flags, counts, µs): sent as a float so no
    #: client has to guess an integer encoding (bytewise or C-cast, mavlink.io
    #: services/parameter.html "Parameter encoding"), refused if fractional
    integral: bool = False

    def __post_init__(self) -> None:
        n = self.name
        if not isinstance(n, str) or len(n) > NAME_MAX_LEN or not _NAME_RE.match(n):
            raise ValueError(f"ParamDef {n!r}: name must be uppercase GROUP_THING, "
                             f"at most {NAME_MAX_LEN} characters")
        if not _GROUP_RE.match(self.group) or not n.startswith(self.group + "_"):
            raise ValueError(f"ParamDef {n}: group {self.group!r} must be the uppercase "
                             f"name prefix before '_'")
        if not isinstance(self.type, ParamType):
            raise ValueError(f"ParamDef {n}: type must be a ParamType, got {self.type!r}")
        for label in ("default", "min", "max"):
            v = getattr(self, label)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"ParamDef {n}: {label} must be a finite number, got {v!r}")
            if self.type is not ParamType.REAL32:
                if not float(v).is_integer():
                    raise ValueError(f"ParamDef {n}: {label} {v!r} is not an integer "
                                     f"({self.type.name})")
                lo, hi = _INT_RANGE[self.type]
                if not lo <= v <= hi:
                    raise ValueError(f"ParamDef {n}: {label} {v!r} outside {self.type.name} "
                                     f"range [{lo}, {hi}]")
        if not self.min <= self.max:
            raise ValueError(f"ParamDef {n}: min {self.min!r} > max {self.max!r}")
        if not self.min <= self.default <= self.max:
            raise ValueError(f"ParamDef {n}: default {self.default!r} outside "
                             f"[{self.min!r}, {self.max!r}]")
        if self.integral and not all(float(v).is_integer() for v in (self.default, self.min, self.max)):
            raise ValueError(f"ParamDef {n}: integral parameter needs whole default, min and max")

    def validate(self, value: object) -> tuple[SetResult, float | int]:
        """``(result, value as it would be stored)``; never raises."""
        result, v = _coerce(self.type, value, self.min, self.max)
        if result is SetResult.OK and self.integral and not float(v).is_integer():
            return SetResult.WRONG_TYPE, 0
        return result, v

    def refusal(self, value: object) -> tuple[str | None, float | int]:
        """``(why value cannot be stored, with the range; or None, the value as stored)``:
        the one wording a file's loader puts after its file and key."""
        result, v = self.validate(value)
        if result is SetResult.OK:
            return None, v
        return f"{result.value} (range {self.min:g}..{self.max:g})", v


class ParamHandle:
    """Live view of one parameter for hot paths: read ``.value``.  Never
    assign it; use :meth:`ParamRegistry.set` (range check, version, dirty)."""

    __slots__ = ("definition", "index", "value")

    def __init__(self, definition: ParamDef, index: int, value: float | int) -> None:
        self.definition = definition
        self.index = index
        self.value = value

    def __repr__(self) -> str:
        return f"ParamHandle({self.definition.name}={self.value!r}, index={self.index})"


@dataclass(frozen=True, slots=True)
class LoadReport:
    """What :meth:`ParamRegistry.load_bytes` did with a stored blob.

    ``found`` is ``False`` for an empty store.  ``loaded``: names applied;
    ``missing``: declared names absent from the blob (defaults kept);
    ``unknown``: stored names not declared here (kept, written back on the
    next save); ``refused``: ``(name, stored value, SetResult)`` of stored
    values that failed validation (defaults kept).
    """

    found: bool
    loaded: tuple[str, ...] = ()
    missing: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()
    refused: tuple[tuple[str, object, SetResult], ...] = ()


class ParamRegistry:
    """All parameters of one firmware instance (no global state).

    ``defs`` is typically the concatenation of every module's declarations;
    two definitions with the same name raise ``ValueError``.
    """

    __slots__ = ("_handles", "_by_name", "_unknown", "version", "dirty")

    def __init__(self, defs: Iterable[ParamDef]) -> None:
        by_name: dict[str, ParamDef] = {}
        for d in defs:
            if not isinstance(d, ParamDef):
                raise ValueError(f"ParamRegistry: expected ParamDef, got {d!r}")
            if d.name in by_name:
                raise ValueError(f"ParamRegistry: duplicate parameter name {d.name}")
            by_name[d.name] = d
        self._handles: tuple[ParamHandle, ...] = tuple(
            ParamHandle(d, i, d.validate(d.default)[1])
            for i, d in enumerate(sorted(by_name.values(), key=lambda d: d.name)))
        self._by_name: dict[str, ParamHandle] = {h.definition.name: h for h in self._handles}
        self._unknown: dict[str, object] = {}
        self.version = 0
        self.dirty = False

    @property
    def count(self) -> int:
        """Number of declared parameters (MAVLink ``param_count``)."""
        return len(self._handles)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def defs(self) -> Iterator[ParamDef]:
        """Definitions in index (name-sorted) order."""
        return (h.definition for h in self._handles)

    def handle(self, name: str) -> ParamHandle:
        """The live handle of ``name``; ``KeyError`` naming it if undeclared."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"ParamRegistry: unknown parameter {name!r}") from None

    def find(self, name: str) -> ParamHandle | None:
        """Like :meth:`handle` but ``None`` for an unknown name (GCS input)."""
        return self._by_name.get(name)

    def get(self, name: str) -> float | int:
        """Current value of ``name`` (``KeyError`` if undeclared).

        One dict look-up (the firmware's 50 Hz modules ask dozens of times a frame)."""
        try:
            return self._by_name[name].value
        except KeyError:
            raise KeyError(f"ParamRegistry: unknown parameter {name!r}") from None

    def index_of(self, name: str) -> int:
        """MAVLink ``param_index`` of ``name`` (``KeyError`` if undeclared)."""
        return self.handle(name).index

    def by_index(self, index: int) -> ParamHandle | None:
        """Handle at ``index``, or ``None`` outside ``0..count-1``."""
        if isinstance(index, int) and 0 <= index < len(self._handles):
            return self._handles[index]
        return None

    def set(self, name: str, value: object) -> SetResult:
        """Validate and store ``value``; never raises on bad input.

        A refused value leaves the stored one untouched.  ``version``
        increments on every ``OK``; ``dirty`` is raised only if the stored
        value actually changed (so re-sending a value does not cost a save).
        """
        h = self._by_name.get(name) if isinstance(name, str) else None
        if h is None:
            return SetResult.UNKNOWN
        if h.definition.read_only:
            return SetResult.READ_ONLY
        result, v = h.definition.validate(value)
        if result is not SetResult.OK:
            return result
        if v != h.value:
            h.value = v
            self.dirty = True
        self.version += 1
        return SetResult.OK

    def apply_overrides(self, values: Mapping[str, object], source: str) -> None:
        """Apply configuration overrides (e.g. ``configs/params_default.toml``).

        Unlike :meth:`set` this is for trusted files: the first bad entry
        raises ``ValueError(f"{source}: {name}: {reason}")`` and nothing is
        applied.
        """
        checked = []
        for name, value in values.items():
            h = self._by_name.get(name)
            if h is None:
                raise ValueError(f"{source}: {name}: {SetResult.UNKNOWN.value}")
            result, v = h.definition.validate(value)
            if result is not SetResult.OK:
                raise ValueError(f"{source}: {name}: {result.value} ({value!r})")
            checked.append((h, v))
        for h, v in checked:
            h.value = v
        if checked:
            self.version += 1
            self.dirty = True

    def reset_to_defaults(self) -> None:
        """Every parameter back to its default (AeroQuad serial ``I``)."""
        for h in self._handles:
            h.value = h.definition.validate(h.definition.default)[1]
        self.version += 1
        self.dirty = True

    def to_bytes(self) -> bytes:
        """The store blob: every declared value plus the kept unknown ones."""
        values: dict[str, object] = dict(self._unknown)
        values.update((h.definition.name, h.value) for h in self._handles)
        doc = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION,
               "values_by_name": dict(sorted(values.items()))}
        return (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode("utf-8")

    def load_bytes(self, blob: bytes) -> LoadReport:
        """Apply a stored blob by name; see :class:`LoadReport`.

        A blob that is not UTF-8 JSON of the ``fcsim.params/1`` schema raises
        :class:`ParamStoreError` and leaves the registry unchanged; the caller
        decides (typically: report it and fly on defaults).
        """
        values = _parse_blob(blob)
        loaded, refused, unknown, apply = [], [], {}, []
        for name, raw in values.items():
            h = self._by_name.get(name)
            if h is None:
                unknown[name] = raw
                continue
            if h.definition.read_only:
                continue
            result, v = h.definition.validate(raw)
            if result is SetResult.OK:
                apply.append((h, v))
                loaded.append(name)
            else:
                refused.append((name, raw, result))
        for h, v in apply:
            h.value = v
        self._unknown = unknown
        missing = tuple(h.definition.name for h in self._handles
                        if h.definition.name not in values)
        self.version += 1
        self.dirty = False
        return LoadReport(True, tuple(loaded), missing, tuple(sorted(unknown)), tuple(refused))

    def save(self, storage: ParamStorage) -> None:
        """Write every value to ``storage`` (atomic by the protocol's contract)."""
        storage.save(self.to_bytes())
        self.dirty = False

    def save_if_dirty(self, storage: ParamStorage) -> bool:
        """Save only if a value changed since the last save/load; ``True`` if saved."""
        if not self.dirty:
            return False
        self.save(storage)
        return True

    def load(self, storage: ParamStorage) -> LoadReport:
        """Load from ``storage``; an empty store gives ``LoadReport(found=False)``."""
        blob = storage.load()
        if blob is None:
            return LoadReport(False, missing=tuple(h.definition.name for h in self._handles))
        return self.load_bytes(blob)

    def to_metadata_json(self) -> str:
        """GCS metadata of every parameter, in index order, as JSON text."""
        rows = [{"index": h.index, "name": d.name, "type": d.type.name, "mav_type": int(d.type),
                 "default": h.definition.validate(d.default)[1], "min": d.min, "max": d.max,
                 "unit": d.unit, "description": d.description, "group": d.group,
                 "reboot_required": d.reboot_required, "read_only": d.read_only}
                for h in self._handles for d in (h.definition,)]
        return json.dumps({"schema": META_SCHEMA, "parameters": rows}, indent=1)


def _parse_blob(blob: bytes) -> dict[str, object]:
    """Decode and check the envelope of a store blob; ``ParamStoreError`` if unusable."""
    try:
        doc = json.loads(bytes(blob).decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ParamStoreError(f"parameter store: not UTF-8 text ({e.reason} at byte "
                              f"{e.start})") from None
    except json.JSONDecodeError as e:
        raise ParamStoreError(f"parameter store: not valid JSON ({e.msg} at line {e.lineno} "
                              f"column {e.colno})") from None
    if not isinstance(doc, dict):
        raise ParamStoreError(f"parameter store: top level must be a JSON object, "
                              f"got {type(doc).__name__}")
    if doc.get("schema") != SCHEMA:
        raise ParamStoreError(f"parameter store: key 'schema' is {doc.get('schema')!r}, "
                              f"expected {SCHEMA!r}")
    ver = doc.get("schema_version")
    if isinstance(ver, bool) or not isinstance(ver, int) or not 1 <= ver <= SCHEMA_VERSION:
        raise ParamStoreError(f"parameter store: key 'schema_version' is {ver!r}, this "
                              f"firmware reads 1..{SCHEMA_VERSION}")
    values = doc.get("values_by_name")
    if not isinstance(values, dict):
        raise ParamStoreError("parameter store: key 'values_by_name' must be a JSON object, "
                              f"got {type(values).__name__}")
    return values
