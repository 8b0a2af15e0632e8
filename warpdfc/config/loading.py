"""Reading configs: YAML files (YAML 1.2 floats, no duplicate keys), ``--set KEY=VALUE``
overrides, data-file paths relative to the config file, and writing a config back as YAML.
Nothing here validates values beyond the key names: `warpdfc.validation` does."""
from __future__ import annotations

import copy
import os
import re
from collections.abc import Mapping
from typing import Any

import yaml

from warpdfc.config.keys import key_spec
from warpdfc.config.schema import Spec, make_error, set_dotted

# --------------------------------------------------------------------------------------------
# YAML and overrides


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads ``1e-6`` as a float (YAML 1.2) and refuses duplicate keys."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            try:
                key = self.construct_object(key_node, deep=True)
                dup = key in seen
                seen.add(key)
            except TypeError:
                continue
            if dup:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
        return super().construct_mapping(node, deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def _yaml_problem(e: Exception) -> str:
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    problem = getattr(e, "problem", None) or str(e)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return " ".join(f"{problem}{where}".split())


def parse_override(item: str) -> tuple[str, Any]:
    """``"material.tau0=200"`` -> ``("material.tau0", 200)``; VALUE is a YAML value
    (``auto``, ``null``, ``[0,0,-9.81]``, ``{distribution: uniform, min: 1e-3, max: 3e-3}``)."""
    allowed = "must be KEY=VALUE, e.g. material.tau0=200"
    if not isinstance(item, str) or "=" not in item:
        raise make_error("--set", item, allowed)
    key, _, raw = item.partition("=")
    key = key.strip()
    if not key or any(c.isspace() for c in key):
        raise make_error("--set", item, allowed)
    try:
        value = yaml.load(raw, Loader=_Loader) if raw.strip() else None
    except yaml.YAMLError as e:
        raise make_error(f"--set {key}", raw, "must be a YAML value",
                         f"--set {key}: got {raw!r}; must be a YAML value "
                         f"({_yaml_problem(e)})") from None
    return key, value


def apply_overrides(cfg: dict, overrides=(), *, scenes: Mapping[str, Mapping[str, Spec]]) -> dict:
    """Apply ``KEY=VALUE`` strings to a copy of raw config `cfg` (no validation of values);
    `scenes` (scene.kind -> its keys) says which scene keys exist."""
    cfg = copy.deepcopy(cfg)
    for item in overrides or ():
        key, value = parse_override(item)
        if key.split(".")[0] == "sweep":
            raise make_error(f"--set {key}", value, "--set cannot change the sweep",
                             f"--set {key}: unknown key; --set takes config keys, not sweep "
                             f"entries (edit the sweep in the file)")
        key_spec(cfg, key, scenes, errkey=f"--set {key}")
        set_dotted(cfg, key, value)
    return cfg


_PATH_KEYS = ("scene.file", "scene.gcode")


def _rebase_paths(cfg: dict, base: str) -> None:
    """Make relative paths (``scene.file``, ``scene.gcode``, also as sweep values) relative to `base`."""
    def fix(p):
        return os.path.join(base, p) if isinstance(p, str) and not os.path.isabs(p) else p

    sc = cfg.get("scene")
    if isinstance(sc, dict):
        for name in (k.split(".", 1)[1] for k in _PATH_KEYS):
            if name in sc:
                sc[name] = fix(sc[name])
    sw = cfg.get("sweep")
    if not isinstance(sw, dict):
        return
    for block in ("grid", "zip"):
        b = sw.get(block)
        if isinstance(b, dict):
            for k in _PATH_KEYS:
                if isinstance(b.get(k), list):
                    b[k] = [fix(p) for p in b[k]]
    if isinstance(sw.get("cases"), list):
        for c in sw["cases"]:
            if isinstance(c, dict):
                for k in _PATH_KEYS:
                    if k in c:
                        c[k] = fix(c[k])


def read_mapping(path: str, what: str) -> dict:
    """The YAML mapping in file `path` (YAML 1.2 floats, no duplicate keys), not yet validated;
    raises `InputError` naming the file for one that cannot be read or is not a mapping.
    `what`: what the file must hold, in words (for the error)."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            raw = yaml.load(fh, Loader=_Loader)
    except OSError as e:
        raise make_error(path, None, "must be a readable YAML file",
                         f"{path}: cannot read the file ({e.strerror or e}); "
                         f"must be a readable YAML file of {what}") from None
    except UnicodeDecodeError as e:
        raise make_error(path, None, "must be UTF-8 text",
                         f"{path}: not UTF-8 text ({e.reason}); must be a YAML file of {what}") \
            from None
    except yaml.YAMLError as e:
        raise make_error(path, None, "must be valid YAML",
                         f"{path}: invalid YAML ({_yaml_problem(e)}); must be a YAML mapping "
                         f"of {what}") from None
    if not isinstance(raw, dict):
        got = "an empty file" if raw is None else f"a {type(raw).__name__}"
        raise make_error(path, raw, f"must be a YAML mapping of {what}",
                         f"{path}: got {got}; must be a YAML mapping of {what}")
    return raw


def read_config(path: str, overrides=(), *, scenes: Mapping[str, Mapping[str, Spec]]) -> dict:
    """Read YAML file `path` and apply ``--set`` `overrides` (``["material.tau0=200", ...]``):
    the raw config, its values not yet validated (`warpdfc.validation.load_config` does both).
    `scenes`: scene.kind -> its keys, for the overrides' names.

    Relative data-file paths (``scene.file``, ``scene.gcode``) are taken relative to the config file's
    directory and resolved to absolute paths.
    """
    raw = read_mapping(path, "config keys (name, device, seed, material, scene, solver, output, sweep)")
    raw = apply_overrides(raw, overrides, scenes=scenes)
    _rebase_paths(raw, os.path.dirname(os.path.abspath(os.fspath(path))))
    return raw


class _Dumper(yaml.SafeDumper):
    """Block mappings; lists of scalars in flow style (``gravity: [0.0, 0.0, -9.81]``)."""

    def represent_list(self, data):
        flow = all(not isinstance(x, (dict, list, tuple)) for x in data)
        return self.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _Dumper.represent_list)
_Dumper.add_representer(tuple, _Dumper.represent_list)


def dump_config(cfg: dict) -> str:
    """YAML text of a (resolved) config, in its key order; `load_config` reads it back."""
    return yaml.dump(cfg, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=100)


