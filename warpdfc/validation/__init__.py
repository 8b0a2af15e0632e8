"""Validation: everything checked before a case runs. `sweep` (`validate_config`,
`load_config`, sweep expansion), `case` (one case: schema, checks across keys, the scene's
checks, the step check) and `limits` (the engine's limits). It imports config, scenes, walls
and physics, never the engine or the run, and so never Warp."""
