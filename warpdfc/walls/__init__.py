"""Padded walls: the kinds and their host description (`base`: `WallKind`, `WallSpec`, NumPy
distances, the rows the kernels read) and their device side (`device`: the `Wall` struct and
`wall_contact`). `base` imports no Warp, so validation and scenes can use it."""
