"""Scene ``print`` (`scene.PrintScene`), by concern: `plan` (the geometry and the nozzle's path),
`particles` (insertion batches, blocks), `sections` (strand cross-sections and their metrics),
`buildability` (failure criteria, Roussel), `layers` (the record of the layers both depositions
keep) and `scene` (the scene class and the per-case objects whose methods are the hooks)."""
