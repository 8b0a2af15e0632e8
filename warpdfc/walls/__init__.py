"""Padded walls, one module per wall type (`plane`, `cylinder`, `cone`, `box`: config keys,
`WallSpec` fields, NumPy distance, export mesh), listed in `registry` with the keys every wall has;
`shape` (`WallKind`, the `WallType` interface), `base` (`WallSpec`, the rows the kernels read) and
the device side (`device`: the `Wall` struct and `wall_contact`, one branch per kind). All but
`device` import no Warp, so validation and scenes can use them."""
