"""The one figure style, for the paper's figures (:mod:`tlsph.viz.plots`), ``tlsph view`` and ``tlsph compare``
(:mod:`tlsph.viz.view`, :mod:`tlsph.viz.bodies`) and a sweep's figures (:func:`tlsph.driver.sweep.figures`); the
figure itself and its atomic save are :mod:`tlsph.io.figure` (the Result's notebook view draws with them too).

* the labels of the profile fields (:data:`FIELDS`) and of time and energy, the zoom
  on the damage zone (:data:`ZOOM_HALF`), the grid of the axes (:func:`grid`);
* the house style of every text (:func:`house`: L/c$_e$, 1e5 mm/s, Greek symbols), the legend below the axes
  (:func:`legend_below`), the strain axis linear below eps_f and logarithmic above (:func:`strain_axis`);
* the positions an exact solution of the bar is drawn at (:func:`exact_x`: every jump resolved);
* :func:`figure_and_axes`, a figure with its one gridded axes.

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section.
"""

from __future__ import annotations

import re

import numpy as np

from tlsph.io.figure import DPI, figure

TIME_LABEL = "t / (L/c$_e$) [-]"
ENERGY_UNIT = "mJ/mm$^2$"  # energies per unit cross-section
ZOOM_HALF = 15.0  # [mm] half window of the centre zoom on the damage zone (the particle figures, tlsph view)
FIELDS = {  # profile field -> axis label (the paper's figures; tlsph view names u's x component)
    "omega": "damage $\\omega$ [-]",
    "eps": "strain $\\varepsilon_x$ [-]",
    "sigma": "stress $\\sigma_x$ [MPa]",
    "u": "displacement u [mm]",
}
EXACT_INDEX = {"u": 0, "eps": 2, "sigma": 3}  # the fields of the exact solution: index into Bar.fields
GRID_ALPHA = 0.3



# -- house style -------------------------------------------------------------------------------------------------

_RULES = (  # applied outside $...$ only
    (re.compile(r"\bL/c_e\b"), "L/c$_e$"),
    (re.compile(r"\b(\d+(?:\.\d+)?)e\+?0*(\d+)(?= ?mm/s)"), r"\1e\2"),  # 1e+05 mm/s -> 1e5 mm/s
    (re.compile(r"\beps_([a-z])\b"), r"$\\varepsilon_\1$"),
    (re.compile(r"\blambda\b"), r"$\\lambda$"),
    (re.compile(r"\bomega\b"), r"$\\omega$"),
    (re.compile(r"<="), "\u2264"),
)


def house(text: str) -> str:
    """The house style of a figure text: L/c_e -> L/c$_e$, 1e+05 mm/s -> 1e5 mm/s, eps_f, lambda, omega as
    symbols, <= as a sign; text between $ signs (mathtext) is left alone, and so is a text with an odd number
    of $ signs."""
    parts = text.split("$")
    if len(parts) % 2 == 0:
        return text
    for i in range(0, len(parts), 2):
        for pattern, repl in _RULES:
            parts[i] = pattern.sub(repl, parts[i])
    return "$".join(parts)


def velocity_text(v: float) -> str:
    """1e5 mm/s, 7e4 mm/s, 1.25e5 mm/s: the one way every figure writes a velocity."""
    m, e = f"{float(v):.3e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"{m}e{int(e)} mm/s"


def visible_len(text: str) -> int:
    """Characters a text shows: each mathtext command counts as one."""
    def math(m):
        return re.sub(r"[_^{}\\]", "", re.sub(r"\\[a-zA-Z]+", "x", m.group(0)))[1:-1]
    return len(re.sub(r"\$[^$]*\$", math, text))


def grid(ax) -> None:
    ax.grid(True, alpha=GRID_ALPHA)


def legend_below(fig, axes, extra=(), fontsize: float = 8) -> None:
    """One legend for the whole figure, below the axes (off the data): the labelled lines of ``axes`` (each label
    once) and the (handle, label) pairs of ``extra``. The figure grows by the legend's height."""
    hs, ls = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in ls:
                hs.append(h)
                ls.append(lab)
    for h, lab in extra:
        hs.append(h)
        ls.append(lab)
    if not hs:
        return
    width = fig.get_figwidth()
    col = 0.8 + max(visible_len(house(lab)) for lab in ls) * 0.068 * fontsize / 8
    ncols = max(1, min(len(ls), int(width // col)))
    rows = -(-len(ls) // ncols)
    fig.set_size_inches(width, fig.get_figheight() + 0.2 * rows * fontsize / 8 + 0.1)
    fig.legend(hs, ls, loc="outside lower center", ncols=ncols, fontsize=fontsize, frameon=False)


def strain_axis(ax, eps_f: float | None, top: float, bottom: float = -0.005) -> None:
    """A strain axis that shows the waves (|eps| of order eps_i) and the localised peak (up to many eps_f) at once:
    linear below eps_f, logarithmic above it (symlog), with a dotted line at eps_f in the legend."""
    lin = float(eps_f) if eps_f else 0.05
    top = max(float(top), 2 * lin)
    ax.set_yscale("symlog", linthresh=lin, linscale=2.0)
    bottom = max(min(bottom, -0.05 * lin), -lin)
    ax.set_ylim(bottom, 1.3 * top)
    step = 10 ** np.floor(np.log10(lin / 3))
    step *= 2 if lin / step > 6 else 1
    ticks = list(np.arange(0.0, lin * (1 + 1e-9), step)) + list(np.arange(-step, bottom, -step))
    k = np.floor(np.log10(lin)) + 1
    while 10 ** k <= 1.3 * top:
        ticks.append(10 ** k)
        if 3 * 10 ** k <= 1.3 * top:
            ticks.append(3 * 10 ** k)
        k += 1
    ticks = sorted(set(round(float(t), 12) for t in ticks))
    ax.set_yticks(ticks, [f"{t:g}".replace("-", "\u2212") for t in ticks])
    ax.set_yticks([], minor=True)
    ax.axhline(lin, color="0.5", lw=0.8, ls=":",
               label=f"$\\varepsilon_f$ = {lin:g}: axis linear below, logarithmic above")


# -- the exact solution ------------------------------------------------------------------------------------------


def exact_x(bar, t: float, solutions: tuple[bool | None, ...] = (None,), n: int = 2001) -> np.ndarray:
    """The positions along [-L, L] an exact solution of ``bar`` (:class:`tlsph.problem.analytic.Bar`) at time t
    [s] is drawn at: a grid of ``n`` and points just either side of each jump of each of ``solutions`` (softening
    True or False, None: the bar's own; :meth:`~tlsph.problem.analytic.Bar.breakpoints`). x = 0 itself is left out
    (the displacement of the softening solution is two-valued there)."""
    d = 1e-9 * bar.L
    b = np.unique(np.concatenate([bar.breakpoints(t, s) for s in solutions]))
    x = np.clip(np.concatenate([np.linspace(-bar.L, bar.L, n), b - d, b + d]), -bar.L, bar.L)
    return np.unique(x[x != 0])


# -- a figure and its axes ---------------------------------------------------------------------------------------


def figure_and_axes(width: float = 7.0, height: float = 4.2, dpi: float | None = DPI):
    """(:func:`figure`, its one axes with the grid)."""
    fig = figure(width, height, dpi=dpi)
    ax = fig.add_subplot()
    grid(ax)
    return fig, ax
