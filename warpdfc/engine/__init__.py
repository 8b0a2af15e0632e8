"""The engine, on Warp: `model` (static arrays and the `Features` a run uses), `solver` (the
step: neighbour lists, forces, integration, graph replay) and the kernels it launches
(`kernels_contact`, `kernels_integrate`, `kernels_reduce`, `kernels_insertion`). It imports
physics and walls only: nothing here knows a scene kind, a config key or the host run."""
