"""The engine, on Warp: `model` (static arrays and the `Features` a run uses), `state` (the
time-varying arrays, the contact history as structs), `solver` (the step as a sequence of `eval_*`
calls: neighbour lists, forces, integration, graph replay) with the device choices of `policy`,
the kernels it launches (`kernels_neighbours`, `kernels_contact`, `kernels_integrate`,
`kernels_reduce`, `kernels_insertion`) and the contact code pairs and walls share (`contact`).
It imports physics and walls only: nothing here knows a scene kind, a config key or the host
run."""
