"""The paper's science: the FE mesh study, the nonlocal study, calibration of h against l, the SPH sensitivity
study, the report that judges each claim, and `tlsph reproduce`. The plan they read is :mod:`tlsph.plan.paper`."""
