"""tlsph: Total-Lagrangian SPH and explicit FE for strain-softening solids.

SPH as a nonlocal regularisation method (Vignjevic, Djordjevic, Gemkow, De Vuyst & Campbell, CMAME 2014):
a stable Total-Lagrangian SPH solver, a local damage model with linear softening, an explicit FE solver and the
exact solution of the strain-softening bar. Units: mm, tonne, s, N, MPa, mJ.

The package imports nothing heavy at start-up; the API is reached lazily:

    import tlsph
    res = tlsph.run("sph-1d-201", {"material.model": "elastic"}, out="runs/demo")
    cfg = tlsph.load_config("fe-101")
"""

__version__ = "0.2.0"

_LAZY = {
    "run": ("tlsph.runner", "run"),
    "simulate": ("tlsph.runner", "simulate"),
    "load_config": ("tlsph.config", "load_config"),
    "make_config": ("tlsph.config", "make_config"),
    "derive": ("tlsph.config", "derive"),
    "load_result": ("tlsph.results", "load_result"),
    "Bar": ("tlsph.analytic", "Bar"),
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'tlsph' has no attribute {name!r}")


__all__ = list(_LAZY) + ["__version__"]
