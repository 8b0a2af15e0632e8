"""Sweep expansion: the ``sweep`` section of a config into a list of validated cases.

Blocks (all optional) combine as a product, in the order grid x zip x cases:
  grid:  {key: [v1, v2, ...], ...}   cartesian product (first key varies slowest)
  zip:   {key: [v1, v2, ...], ...}   lists of one length, taken together row by row
  cases: [{key: v, ...}, ...]        explicit cases
Keys are dotted config keys (``material.tau0``); a key may appear in one block only.

Each case's id is a short hash of its resolved config (not of its place in the sweep), so the
same case keeps its id when the sweep is reordered or extended.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass, field

from warpdfc.config.schema import get_dotted, make_error, set_dotted
from warpdfc.errors import InputError
from warpdfc.validation.case import validate_case
from warpdfc.validation.keys import key_spec, read_config, resolve

__all__ = ["Case", "expand_sweep", "normalize_sweep", "case_id", "case_table", "param_keys", "validate_config",
           "load_config"]

BLOCKS = ("grid", "zip", "cases")
ID_LENGTH = 10
ID_EXCLUDED = ("name", "device", "sweep", "error")
"""Top-level keys that do not change the physics (``error`` chooses companion runs beside the
case, not the case), so are left out of the case id."""
_UNSWEEPABLE = ("name", "device")
_UNSWEEPABLE_SECTIONS = ("error",)


@dataclass
class Case:
    """One case of a sweep.

    Attributes:
        id: short hex hash of the resolved config (`case_id`).
        params: swept dotted key -> resolved value in this case, keys in `param_keys` order
            (grid keys, zip keys, then cases keys in order of first appearance); a key set by
            only some ``cases`` entries holds the base value in the others.
        config: the fully resolved config of this case, without ``sweep``.
    """

    id: str
    params: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)


def case_id(config: dict) -> str:
    """Short hex sha256 of the canonical JSON of a resolved config, without name/device/sweep."""
    body = {k: v for k, v in config.items() if k not in ID_EXCLUDED}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:ID_LENGTH]


def _check_key(base: dict, key, errkey: str):
    if not isinstance(key, str):
        raise make_error(errkey, key, "must be a dotted config key such as material.tau0")
    spec = key_spec(base, key, errkey=errkey)
    if key in _UNSWEEPABLE or key.split(".")[0] in _UNSWEEPABLE_SECTIONS:
        raise make_error(errkey, key, "cannot be swept",
                         f"{errkey}: cannot be swept ({key} does not change the physics; "
                         f"sweepable keys are those of material, scene, solver, output and seed)")
    if key == "scene.kind":
        raise make_error(errkey, key, "cannot be swept",
                         f"{errkey}: cannot be swept (run one sweep per scene kind)")
    return spec


def _check_list(values, errkey: str, spec) -> list:
    allowed = "must be a non-empty list of values"
    if not isinstance(values, (list, tuple)) or len(values) == 0:
        raise make_error(errkey, values, allowed + f" ({spec.allowed.removeprefix('must be ')})")
    return [spec.check(v, f"{errkey}[{i}]") for i, v in enumerate(values)]


def normalize_sweep(sweep, base: dict) -> dict:
    """Check the structure of a ``sweep`` section against the (resolved) base config `base`:
    known blocks, valid dotted keys, non-empty lists, equal zip lengths, no key in two blocks,
    each value valid for its key. Returns the sweep with values normalised; empty blocks
    dropped (``{}`` for no sweep)."""
    if sweep is None:
        return {}
    if not isinstance(sweep, dict):
        raise make_error("sweep", sweep, "must be a mapping with blocks grid, zip, cases")
    for b in sweep:
        if b not in BLOCKS:
            raise make_error(f"sweep.{b}", b, "allowed keys in sweep: grid, zip, cases",
                             f"sweep.{b}: unknown key; allowed keys in sweep: grid, zip, cases")
    out: dict = {}
    owner: dict[str, str] = {}  # swept key -> block

    def claim(key, block, errkey):
        if key in owner and owner[key] != block:
            raise make_error(errkey, key, "a key may be swept in one block only",
                             f"{errkey}: {key} is already swept in sweep.{owner[key]}; a key "
                             f"may be swept in one block only")
        owner[key] = block

    for block in ("grid", "zip"):
        b = sweep.get(block)
        if b is None or b == {}:
            continue
        if not isinstance(b, dict):
            raise make_error(f"sweep.{block}", b, "must be a mapping of dotted keys to lists")
        nb = {}
        for key, values in b.items():
            errkey = f"sweep.{block}.{key}"
            spec = _check_key(base, key, errkey)
            claim(key, block, errkey)
            nb[key] = _check_list(values, errkey, spec)
        if block == "zip":
            lengths = {k: len(v) for k, v in nb.items()}
            if len(set(lengths.values())) > 1:
                desc = ", ".join(f"{k}: {n}" for k, n in lengths.items())
                raise make_error("sweep.zip", lengths, "all lists must have the same length",
                                 f"sweep.zip: got lists of lengths {desc}; all lists in zip "
                                 f"must have the same length")
        out[block] = nb

    cases = sweep.get("cases")
    if cases is not None and cases != []:
        if not isinstance(cases, (list, tuple)):
            raise make_error("sweep.cases", cases, "must be a list of mappings {key: value}")
        nc = []
        for j, c in enumerate(cases):
            if c is None:
                c = {}
            if not isinstance(c, dict):
                raise make_error(f"sweep.cases[{j}]", c, "must be a mapping {key: value}")
            entry = {}
            for key, value in c.items():
                errkey = f"sweep.cases[{j}].{key}"
                spec = _check_key(base, key, errkey)
                claim(key, "cases", errkey)
                entry[key] = spec.check(value, errkey)
            nc.append(entry)
        out["cases"] = nc
    return out


def _fmt(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.12g}"
    if isinstance(v, (int, str)):
        return str(v)
    return json.dumps(v, separators=(",", ":"))


def expand_sweep(cfg: dict) -> list[Case]:
    """Expand a config (raw or resolved) into its cases, each validated with `validate_case`.

    No sweep: one case with empty params. Raises `InputError` for a bad sweep, for a case that
    is invalid (the message names the case's swept values) and for two cases that resolve to
    the same config.
    """
    if not isinstance(cfg, dict):
        raise make_error("config", cfg, "must be a mapping of config sections")
    base = resolve({k: v for k, v in cfg.items() if k != "sweep"})
    sweep = normalize_sweep(cfg.get("sweep"), base)

    grid = sweep.get("grid", {})
    zipped = sweep.get("zip", {})
    grid_rows = [dict(zip(grid, row)) for row in itertools.product(*grid.values())]
    n_zip = len(next(iter(zipped.values()))) if zipped else 1
    zip_rows = [{k: v[i] for k, v in zipped.items()} for i in range(n_zip)]
    case_rows = sweep.get("cases") or [{}]

    keys: list[str] = list(grid) + list(zipped)
    for c in case_rows:
        keys += [k for k in c if k not in keys]

    assignments = [{**g, **z, **c} for g in grid_rows for z in zip_rows for c in case_rows]
    n = len(assignments)
    cases: list[Case] = []
    seen: dict[str, int] = {}
    for i, assign in enumerate(assignments):
        raw = copy.deepcopy(base)
        for k, v in assign.items():
            set_dotted(raw, k, copy.deepcopy(v))
        try:
            resolved = validate_case(raw)
        except InputError as e:
            where = ", ".join(f"{k}={_fmt(v)}" for k, v in assign.items())
            ctx = f" (in sweep case {i + 1} of {n}: {where})" if where else ""
            raise make_error(e.key, e.value, e.allowed, f"{e}{ctx}") from None
        cid = case_id(resolved)
        if cid in seen:
            j = seen[cid]
            raise make_error("sweep", assign, "every case must differ",
                             f"sweep: cases {j + 1} and {i + 1} of {n} resolve to the same config "
                             f"(id {cid}: {_fmt(cases[j].params)} and {_fmt(assign)}); every "
                             f"case must differ")
        seen[cid] = i
        params = {k: get_dotted(resolved, k) for k in keys}
        cases.append(Case(cid, params, resolved))
    return cases


def param_keys(cases: list[Case]) -> list[str]:
    """The swept dotted keys, in the order of `Case.params`."""
    keys: list[str] = []
    for c in cases:
        keys += [k for k in c.params if k not in keys]
    return keys


def case_table(cases: list[Case]) -> str:
    """Plain-text table: a header (``id`` and the swept keys), then one row per case."""
    keys = param_keys(cases)
    rows = [["id", *keys]] + [[c.id, *(_fmt(c.params.get(k, "")) for k in keys)]
                              for c in cases]
    widths = [max(len(r[j]) for r in rows) for j in range(len(rows[0]))]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip()
                     for r in rows)


def validate_config(cfg: dict) -> dict:
    """Validate a config dict and return it fully resolved (defaults filled, a new dict).

    With a ``sweep`` section, the sweep's structure and every case it expands to are validated
    too (cross-key checks are made per case, not on the base), and the resolved config keeps
    the normalised ``sweep``. An empty or null ``sweep`` is dropped.
    """
    if isinstance(cfg, dict) and cfg.get("sweep") not in (None, {}):
        base = resolve({k: v for k, v in cfg.items() if k != "sweep"})
        sweep = normalize_sweep(cfg["sweep"], base)
        if sweep:
            expand_sweep({**base, "sweep": sweep})
            return {**base, "sweep": sweep}
        return validate_case(base)
    return validate_case({k: v for k, v in cfg.items() if k != "sweep"} if isinstance(cfg, dict)
                         else cfg)


def load_config(path: str, overrides=()) -> dict:
    """Read YAML file `path`, apply ``--set`` `overrides` (``["material.tau0=200", ...]``),
    validate (sweep cases included) and return the resolved config. Relative data-file paths
    (``scene.file``) are taken relative to the config file's directory."""
    return validate_config(read_config(path, overrides))
