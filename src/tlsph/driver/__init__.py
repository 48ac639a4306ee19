"""Running things: one config (the runner: model, integrator, observers, result folder), a list of runs (the study
driver, serial or on Dask) and sweep files."""
