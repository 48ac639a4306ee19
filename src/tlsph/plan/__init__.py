"""What is run, declared as data: the paper's study (:mod:`tlsph.plan.paper`: velocities, meshes, experiments, the
nonlocal and calibration runs, output folders, figure names) and the built-in cases built from it
(:mod:`tlsph.plan.cases`). Nothing here imports the config or a solver, so ``tlsph cases`` answers at once."""
