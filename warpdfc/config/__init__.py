"""The config layer: `schema` (the `Spec` machinery and its one-line errors), `keys` (every key
with its default, range and units; `resolve` checks a config against them) and `loading` (YAML
files, ``--set`` overrides, writing configs back). It checks keys, types and ranges only;
the checks that need the physics or a scene are `warpdfc.validation`'s."""
