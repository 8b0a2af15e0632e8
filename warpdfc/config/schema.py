"""The schema machinery: a `Spec` per config key (default, range, units, long name), the
constructors of the tables in `warpdfc.config.keys` (`num`, `integer`, `choice`, ...), and the
one-line `InputError` every problem raises (``<dotted key>: got <value>; <what is allowed>``)."""
from __future__ import annotations

import copy
import difflib
import math
import numbers
import re
from dataclasses import dataclass
from typing import Any, Callable

from warpdfc.errors import InputError

# --------------------------------------------------------------------------------------------
# errors


def make_error(key: str, value: Any, allowed: str, message: str | None = None) -> InputError:
    """An `InputError`; `message` (one line) replaces the default ``key: got value; allowed``."""
    err = InputError(key, value, allowed)
    if message is not None:
        err.args = (" ".join(str(message).split()),)
    return err


def _missing(key: str, allowed: str) -> InputError:
    return make_error(key, None, allowed, f"{key}: missing (required); {allowed}")


def _unknown(key: str, where: str, allowed_keys) -> InputError:
    allowed_keys = list(allowed_keys)
    name = key.rsplit(".", 1)[-1]
    text = f"allowed keys in {where}: {', '.join(allowed_keys)}" if where else \
        f"allowed top-level keys: {', '.join(allowed_keys)}"
    close = difflib.get_close_matches(name, allowed_keys, n=1)
    hint = f"; did you mean {close[0]}?" if close else ""
    return make_error(key, name, text, f"{key}: unknown key; {text}{hint}")


# --------------------------------------------------------------------------------------------
# the schema


class _Required:
    def __repr__(self):
        return "REQUIRED"


REQUIRED = _Required()
"""Marks a key without a default: it must be given."""


class _Optional:
    def __repr__(self):
        return "OPTIONAL"


OPTIONAL = _Optional()
"""Marks a key without a default that may be left out: absent, it stays out of the resolved config
(so adding such a key changes neither the resolved configs nor the case ids of configs without it)."""


@dataclass(frozen=True)
class Spec:
    """One config key.

    Attributes:
        default: the value used when the key is absent (`REQUIRED`: it must be given).
        check: ``check(value, key) -> normalised value``; raises `InputError` naming `key`.
        allowed: what is accepted, in words (``must be a number >= 0 (Pa)``).
        units: UDUNITS string for netCDF (``"1"`` dimensionless, ``""`` for non-numbers).
        long_name: a short human name, for netCDF ``long_name``.
        doc: longer explanation.
    """

    default: Any
    check: Callable[[Any, str], Any]
    allowed: str
    units: str = ""
    long_name: str = ""
    doc: str = ""

    def validate(self, value: Any, key: str) -> Any:
        return self.check(value, key)


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and type(v).__name__ != "bool_"


def _bounds_text(gt, ge, lt, le) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    return " and ".join(parts)


def _in_bounds(f, gt, ge, lt, le) -> bool:
    return ((gt is None or f > gt) and (ge is None or f >= ge)
            and (lt is None or f < lt) and (le is None or f <= le))


def _units_suffix(units: str) -> str:
    return f" ({units})" if units and units != "1" else ""


def num(default, units="1", long_name="", doc="", *, gt=None, ge=None, lt=None, le=None,
        null: str | None = None, literals: tuple = (), finite=True) -> Spec:
    """A float. `null`: None is accepted and means this (in words); `literals`: accepted strings
    (``"auto"``); `finite=False` lets +-inf through (NaN never)."""
    b = _bounds_text(gt, ge, lt, le)
    what = "a number" + (f" {b}" if b else "")
    alts = [repr(s) for s in literals] + ([f"null ({null})"] if null else [])
    allowed = "must be " + " or ".join(alts + [what]) + _units_suffix(units)

    def check(v, key):
        if v is None and null:
            return None
        if isinstance(v, str) and v in literals:
            return v
        if not _is_number(v):
            raise make_error(key, v, allowed)
        f = float(v)
        if math.isnan(f) or (finite and math.isinf(f)) or not _in_bounds(f, gt, ge, lt, le):
            raise make_error(key, v, allowed)
        return f

    return Spec(default, check, allowed, units, long_name, doc)


def integer(default, units="1", long_name="", doc="", *, ge=None, le=None) -> Spec:
    """An int (an integral float such as ``1e4`` is accepted and converted)."""
    b = _bounds_text(None, ge, None, le)
    allowed = "must be an integer" + (f" {b}" if b else "") + _units_suffix(units)

    def check(v, key):
        if not _is_number(v) or not math.isfinite(float(v)) or float(v) != int(v):
            raise make_error(key, v, allowed)
        i = int(v)
        if not _in_bounds(i, None, ge, None, le):
            raise make_error(key, v, allowed)
        return i

    return Spec(default, check, allowed, units, long_name, doc)


def flag(default, long_name="", doc="") -> Spec:
    allowed = "must be true or false"

    def check(v, key):
        if not isinstance(v, bool):
            raise make_error(key, v, allowed)
        return v

    return Spec(default, check, allowed, "", long_name, doc)


def choice(default, choices, long_name="", doc="") -> Spec:
    choices = tuple(choices)
    allowed = "must be one of " + ", ".join(choices)

    def check(v, key):
        if not isinstance(v, str) or v not in choices:
            raise make_error(key, v, allowed)
        return v

    return Spec(default, check, allowed, "", long_name, doc)


def text(default, pattern: str, describe: str, long_name="", doc="") -> Spec:
    rx = re.compile(pattern)
    allowed = f"must be {describe}"

    def check(v, key):
        if not isinstance(v, str) or not rx.fullmatch(v):
            raise make_error(key, v, allowed)
        return v

    return Spec(default, check, allowed, "", long_name, doc)


def vec3(default, units="1", long_name="", doc="", *, nonzero=False, normalise=False) -> Spec:
    allowed = "must be a list of 3 finite numbers" + (", not all zero" if nonzero else "") \
        + _units_suffix(units)

    def check(v, key):
        if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(_is_number(c) for c in v):
            raise make_error(key, v, allowed)
        out = [float(c) for c in v]
        if not all(math.isfinite(c) for c in out):
            raise make_error(key, v, allowed)
        n = math.sqrt(sum(c * c for c in out))
        if nonzero and n == 0.0:
            raise make_error(key, v, allowed)
        if normalise and abs(n - 1.0) > 1e-12:  # idempotent: a unit vector is kept as is
            out = [c / n for c in out]
        return out

    return Spec(default, check, allowed, units, long_name, doc)


def custom(default, check, allowed, units="", long_name="", doc="") -> Spec:
    return Spec(default, check, allowed, units, long_name, doc)


@dataclass(frozen=True)
class GroupSpec(Spec):
    """A key whose value is null (the feature is off) or a mapping with its own keys (`fields`);
    its sub-keys are dotted keys too (``material.static_friction.mu``)."""

    fields: dict = None


def group(fields: dict[str, Spec], long_name="", doc="", *, off: str) -> GroupSpec:
    """A null-or-mapping key (null means `off`, in words), each field validated by its `Spec`."""
    allowed = f"must be null ({off}) or a mapping with keys " + ", ".join(fields)

    def check(v, key):
        if v is None:
            return None
        if not isinstance(v, dict):
            raise make_error(key, v, allowed)
        return _section(v, key, fields)

    return GroupSpec(None, check, allowed, "", long_name, doc, fields)



# --------------------------------------------------------------------------------------------
# validation


def _section(v, key, specs: dict[str, Spec], where: str | None = None) -> dict:
    """Validate mapping `v` against `specs`: no unknown keys, required ones present,
    defaults filled (deep-copied), result in schema order."""
    if v is None:
        v = {}
    if not isinstance(v, dict):
        raise make_error(key, v, "must be a mapping with keys " + ", ".join(specs))
    for k in v:
        if not isinstance(k, str) or k not in specs:
            raise _unknown(f"{key}.{k}", where or key, specs)
    out = {}
    for k, spec in specs.items():
        if k in v:
            out[k] = spec.check(v[k], f"{key}.{k}")
        elif spec.default is REQUIRED:
            raise _missing(f"{key}.{k}", spec.allowed)
        elif spec.default is OPTIONAL:
            continue
        else:
            out[k] = spec.check(copy.deepcopy(spec.default), f"{key}.{k}")
    return out


def get_dotted(cfg: dict, dotted: str, default: Any = REQUIRED) -> Any:
    node = cfg
    for p in dotted.split("."):
        if not isinstance(node, dict) or p not in node:
            if default is REQUIRED:
                raise KeyError(dotted)
            return default
        node = node[p]
    return node


def set_dotted(cfg: dict, dotted: str, value: Any) -> None:
    """Set ``cfg[a][b] = value`` for ``"a.b"``, creating (or replacing null) parents."""
    parts = dotted.split(".")
    node = cfg
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[parts[-1]] = value


