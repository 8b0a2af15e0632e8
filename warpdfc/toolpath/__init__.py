"""Toolpaths, in pure NumPy: `path` (the `Toolpath` of `Line`, `Arc` and `Dwell` segments, its
layers and its sampling in time, and `Toolpath.from_config` for a config's ``scene.path``) and
`gcode` (`read_gcode`: G-code as slicers write it, read into a `Toolpath`). It imports only
`errors`: the print scene uses it, it uses nothing of the scenes. docs/toolpaths.md has the rules."""
