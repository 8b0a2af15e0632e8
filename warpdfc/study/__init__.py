"""Studies: sweeps of cases run and written to disk. `runner` (prepare and execute a sweep),
`jobs` (one case as a job), `executors` (local, batch, dask; `dask` the cluster side),
`output` (netCDF files), `convergence` (error against the finest case), `progress`, `bench`."""
