"""Physics: the DFC law on the device (`law`) and its one NumPy mirror (`law_np`), the typed
material and what it derives (`material`), aggregate sizes (`sizes`), the explicit step bounds
(`stability`) and the numerical tolerances the engine runs at (`tolerances`).

Only `law` imports Warp; validation uses the rest, so checking a config never loads Warp.
"""
