"""tlsph: Total-Lagrangian SPH and explicit FE for strain-softening solids.

SPH as a nonlocal regularisation method (Vignjevic, Djordjevic, Gemkow, De Vuyst & Campbell, CMAME 2014):
a stable Total-Lagrangian SPH solver, a local damage model with linear softening, an explicit FE solver and the
exact solution of the strain-softening bar. Units: mm, tonne, s, N, MPa, mJ.

The package imports nothing heavy at start-up; the API is reached lazily:

    import tlsph
    res = tlsph.run("sph-1d-201", {"material.model": "elastic"}, out="runs/demo")
    res                                    # a line; in a notebook a table and a small profile plot
    res.to_dataframe("history")            # pandas DataFrames of the history and (default) the profiles
    res = tlsph.load_result("runs/demo")   # a folder read back (2D/3D: particle snapshots read lazily)
    cfg = tlsph.load_config("fe-101")
    sw = tlsph.run_sweep("examples/sweep-h-dp.toml", workers=2)   # a sweep (docs/studies.md)
    df = tlsph.load_catalogue(sw.out)                             # its catalogue, a pandas DataFrame
"""

__version__ = "0.2.0"

_LAZY = {
    "run": ("tlsph.driver.runner", "run"),
    "simulate": ("tlsph.driver.runner", "simulate"),
    "load_config": ("tlsph.config", "load_config"),
    "make_config": ("tlsph.config", "make_config"),
    "derive": ("tlsph.config", "derive"),
    "load_result": ("tlsph.io.folder", "load_result"),
    "open_run": ("tlsph.io.folder", "open_run"),
    "Result": ("tlsph.io.result", "Result"),
    "Bar": ("tlsph.problem.analytic", "Bar"),
    "RunSpec": ("tlsph.driver.study", "RunSpec"),
    "run_specs": ("tlsph.driver.study", "run_specs"),
    "Manifest": ("tlsph.driver.study", "Manifest"),
    "load_sweep": ("tlsph.driver.sweep", "load_sweep"),
    "run_sweep": ("tlsph.driver.sweep", "run_sweep"),
    "load_catalogue": ("tlsph.driver.sweep", "load_catalogue"),
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'tlsph' has no attribute {name!r}")


__all__ = list(_LAZY) + ["__version__"]


def __dir__():
    # the lazy API is not in the module's namespace until first used: list it (tab completion, dir(tlsph))
    return sorted(set(__all__) | {n for n in globals() if n.startswith("__") and n.endswith("__")})
