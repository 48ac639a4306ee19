"""Measures of a profile along the bar axis, one definition used by every solver, test and report.

* **Damage widths.** ``width_1pct``, ``width_half`` and ``width_full`` are the lengths of the bar axis on which
  omega exceeds 0.01, half its peak, and 0.99. omega is interpolated linearly between the axis points (particles
  or element centres), and the length of the set where the interpolant exceeds the threshold is measured exactly;
  nothing is extrapolated past the first and last point. ``count_*`` is the number of axis points above the
  threshold ("the zone spans N particles/elements").
* **Crack opening.** The displacement that the elastic strain does not explain, integrated over the free bar:
  delta = sum_i w_i (eps_i - sigma_i / M) with w_i the length each axis point stands for (dp or dx). In uniaxial
  tension sigma = (1 - omega) M eps, so delta = sum_i w_i omega_i eps_i: zero for an elastic bar, and the
  displacement jump 4v(t - L/c_e) for the exact local solution, whose strain is a Dirac delta at x = 0.
* **Relative L2 error** over the free bar: ||f - f_ref|| / ||f_ref|| on the axis points (uniform spacing).
* **Relative spread** of a measure over runs (meshes, spacings): (max - min) / mean, infinite when the mean is not
  positive.
* **Crack path** of a 2D body (:func:`crack_path`): the ridge of omega > 0.9 as a curve over one coordinate, and
  the distance between two such paths (:func:`path_distance`).
"""

from __future__ import annotations

import numpy as np

THRESH_1PCT = 0.01
THRESH_FULL = 0.99
CRACK_LEVEL = 0.9  # omega above which a point belongs to the crack (issue 33: "the ridge of omega > 0.9")

SUMMARY_UNITS: dict[str, str] = {
    "n_free": "-", "n_driven": "-", "n_ghost": "-", "n_pairs": "-", "dp": "mm", "h": "mm", "lambda": "-",
    "c_e": "mm/s", "v": "mm/s", "nonlocal_length": "mm", "report_time": "L/c_e", "peak_damage": "-",
    "width_1pct": "mm", "width_half": "mm", "width_full": "mm", "count_1pct": "-", "count_half": "-",
    "count_full": "-", "crack_opening": "mm", "centre_strain": "-", "centre_stress": "MPa",
    **{k: "mJ/mm^2" for k in ("dissipated_damage", "dissipated_damage_Y", "dissipated_numerical",
                              "dissipated_viscosity", "stabilisation_work", "external_work")},
    "energy_error": "-", "steps": "-", "wall_s": "s", "setup_s": "s", "jit_s": "s",
}
"""The unit of every number of a run's summary (docs/results.md): one table for ``tlsph show``, the ``tlsph run``
printout, the catalogue and the sweep figures. Energies are per mm^2 of the bar's cross-section."""


def zone_length(x, omega, threshold: float) -> float:
    """Length of {x : omega(x) > threshold}, omega linear between the points ``x`` (ascending)."""
    x = np.asarray(x, dtype=float)
    w = np.asarray(omega, dtype=float)
    if x.size < 2:
        return 0.0
    a, b = w[:-1], w[1:]
    dx = np.diff(x)
    above_a, above_b = a > threshold, b > threshold
    full = above_a & above_b
    length = float(np.sum(dx[full]))
    part = above_a ^ above_b
    if np.any(part):
        aa, bb, dd = a[part], b[part], dx[part]
        # fraction of the segment where the interpolant is above the threshold
        frac_from_a = (threshold - aa) / (bb - aa)  # crossing position from the left end, in [0, 1]
        frac = np.where(above_a[part], frac_from_a, 1.0 - frac_from_a)
        length += float(np.sum(frac * dd))
    return length


def widths(x, omega) -> dict[str, float]:
    """The three damage widths and counts of a damage profile (see the module docstring)."""
    w = np.asarray(omega, dtype=float)
    peak = float(w.max()) if w.size else 0.0
    half = 0.5 * peak
    out = {
        "peak_damage": peak,
        "width_1pct": zone_length(x, w, THRESH_1PCT),
        "width_half": zone_length(x, w, half) if peak > 0 else 0.0,
        "width_full": zone_length(x, w, THRESH_FULL),
        "count_1pct": int(np.sum(w > THRESH_1PCT)),
        "count_half": int(np.sum(w > half)) if peak > 0 else 0,
        "count_full": int(np.sum(w > THRESH_FULL)),
    }
    return out


def crack_opening(eps, sigma, M: float, weight) -> float:
    """Inelastic opening sum_i w_i (eps_i - sigma_i/M) [mm]; ``weight`` is dp, dx or an array of lengths."""
    eps = np.asarray(eps, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    return float(np.sum(np.asarray(weight) * (eps - sigma / M)))


def rel_l2(f, f_ref) -> float:
    """Relative L2 error ||f - f_ref|| / ||f_ref|| on equally weighted points."""
    f = np.asarray(f, dtype=float)
    r = np.asarray(f_ref, dtype=float)
    den = float(np.sqrt(np.sum(r**2)))
    if den == 0.0:
        raise ValueError("relative L2 error of a zero reference field")
    return float(np.sqrt(np.sum((f - r) ** 2)) / den)


def observed_order(spacings, errors) -> float:
    """Least-squares slope of log(error) against log(spacing)."""
    return float(np.polyfit(np.log(np.asarray(spacings)), np.log(np.asarray(errors)), 1)[0])


def centre_value(x, f):
    """Value at x = 0: the point there, or the mean of the two points that straddle it."""
    x = np.asarray(x, dtype=float)
    f = np.asarray(f, dtype=float)
    k = int(np.argmin(np.abs(x)))
    if abs(x[k]) <= 1e-9 * max(1.0, float(np.ptp(x))):
        return float(f[k])
    right = int(np.searchsorted(x, 0.0))
    return float(0.5 * (f[right - 1] + f[right]))


def relative_spread(values) -> float:
    """(max - min) / mean of ``values`` (a measure over meshes or spacings); inf when the mean is not positive."""
    v = np.asarray(values, dtype=float)
    return float((v.max() - v.min()) / v.mean()) if v.mean() > 0 else float("inf")


def band_widths(s, omega, start, direction, X, V, om, dp: float) -> dict[str, float]:
    """The widths of a damage band that a segment crosses (a 2D body; issue 30's ``band_width`` probe).

    ``s``, ``omega``: the damage sampled along the segment (distance s [mm] from its first end ``start``,
    ascending), ``direction`` its unit vector; ``X`` (n, 3), ``V`` (n,), ``om`` (n,): the body's particles, their
    areas and damage; ``dp`` their spacing [mm]. Returns

    - ``width_half_segment``: the bar's width_half rule along the segment (:func:`zone_length` of omega above half
      its peak on the segment) [mm];
    - ``angle``: the angle between the segment and the band [degrees]: the band's tangent is the principal axis
      (:func:`band_tangent`) of the particles above half the peak within R = max(3 width_half_segment, 4 dp) of
      the crossing point (the sample of peak damage);
    - ``width_half``: width_half_segment |sin(angle)|, the width normal to the band (for a band crossed at right
      angles the two agree) [mm];
    - ``length``: the extent along that tangent of all the particles above omega 0.5 [mm];
    - ``width_integral``: the band's damaged area per unit length where the segment crosses it [mm]: the area of the
      particles above omega 0.5 in the square of half-side R centred on the crossing point and aligned with the
      band, over their extent along the band there (plus dp: each end particle stands for dp along the band). A
      straight band of width w through the square gives w; damage elsewhere in the body (a clamp, a pad, a second
      band farther than R) does not enter, so two segments across one band measure it where each crosses it.

    All zero where the segment sees no damage; the angle is 90 (no correction) with fewer than three particles
    above half the peak near the crossing (no direction to fit)."""
    s = np.asarray(s, float)
    w = np.asarray(omega, float)
    out = {"width_half_segment": 0.0, "angle": 90.0, "width_half": 0.0, "length": 0.0, "width_integral": 0.0}
    peak = float(w.max()) if w.size else 0.0
    if peak <= 0:
        return out
    seg = zone_length(s, w, 0.5 * peak)
    d = np.asarray(direction, float)[:2]
    d = d / np.linalg.norm(d)
    X2 = np.asarray(X, float)[:, :2]
    om = np.asarray(om, float)
    V = np.asarray(V, float)
    cross = np.asarray(start, float)[:2] + s[int(np.argmax(w))] * d
    R = max(3.0 * seg, 4.0 * dp)
    near = (np.linalg.norm(X2 - cross, axis=1) <= R) & (om > 0.5 * peak)
    angle = 90.0
    t = np.array([-d[1], d[0]])  # (no fit: the band taken normal to the segment)
    if np.sum(near) >= 3:
        t = band_tangent(X2[near], V[near])
        angle = float(np.degrees(np.arccos(min(1.0, abs(float(t @ d))))))
    out.update(width_half_segment=seg, angle=angle, width_half=seg * float(np.sin(np.radians(angle))))
    cracked = om > 0.5
    if np.any(cracked):
        proj = X2[cracked] @ t
        out["length"] = float(proj.max() - proj.min()) + dp  # each end particle stands for dp along the band
        rel = X2[cracked] - cross
        along = rel @ t
        local = (np.abs(along) <= R) & (np.abs(rel @ np.array([-t[1], t[0]])) <= R)
        if np.any(local):
            extent = float(along[local].max() - along[local].min()) + dp
            out["width_integral"] = float(np.sum(V[cracked][local])) / extent
    return out


def von_mises(sig: np.ndarray) -> np.ndarray:
    """The von Mises stress sqrt(3/2 s' : s') of stresses (k, 3, 3), s' the deviator [MPa]."""
    dev = sig - np.trace(sig, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    return np.sqrt(1.5 * np.einsum("kab,kab->k", dev, dev))


def band_tangent(P: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The unit principal axis of points P (m, 2) weighted by V: the largest eigenvector of their covariance."""
    c = np.average(P, axis=0, weights=V)
    D = P - c
    C = (D * V[:, None]).T @ D / float(np.sum(V))
    vals, vecs = np.linalg.eigh(C)
    return vecs[:, int(np.argmax(vals))]


CLUSTER_REACH = 2.0  # [spacings] two points above the crack level within this of each other are one crack


def largest_cluster(P: np.ndarray, reach: float) -> np.ndarray:
    """The mask of the largest set of points (m, 2) joined by steps of at most ``reach`` [mm] (connected
    components of the points' neighbour graph, by breadth-first search over a grid of cells of side ``reach``;
    the first such set in point order on a tie)."""
    m = len(P)
    label = np.full(m, -1)
    cells: dict[tuple[int, int], list[int]] = {}
    key = np.floor(P / reach).astype(int)
    for i, (kx, ky) in enumerate(key):
        cells.setdefault((int(kx), int(ky)), []).append(i)
    sizes = []
    for start in range(m):
        if label[start] >= 0:
            continue
        lab, queue, size = len(sizes), [start], 0
        label[start] = lab
        while queue:
            i = queue.pop()
            size += 1
            kx, ky = int(key[i, 0]), int(key[i, 1])
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for j in cells.get((kx + dx, ky + dy), ()):
                        if label[j] < 0 and (P[j, 0] - P[i, 0]) ** 2 + (P[j, 1] - P[i, 1]) ** 2 <= reach * reach:
                            label[j] = lab
                            queue.append(j)
        sizes.append(size)
    return label == int(np.argmax(sizes)) if sizes else np.zeros(0, bool)


def crack_path(X, om, dp: float, level: float = CRACK_LEVEL, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The crack path of a 2D body: the ridge of omega > ``level`` as a curve over the coordinate ``axis`` (0: the
    path y(x), for a crack that runs across x, as the L panel's runs from the re-entrant corner to the left edge).

    ``X`` (n, 2 or 3) the points (particles or cell centres) [mm], ``om`` (n,) their damage, ``dp`` their spacing
    [mm]. The crack is the largest connected set of the points above ``level`` (:func:`largest_cluster`, steps of
    at most :data:`CLUSTER_REACH` dp), so that a separate damaged zone (at a clamp, beside a pad) does not pull the
    path. Its points are binned along ``axis`` in bins of width dp centred on the smallest such coordinate and every
    dp from it; in each bin the path's other coordinate is the omega-weighted mean of its points' (the ridge's
    centre across the band). Returns (s, c): the centres of the bins that hold a point [mm] and the path there
    [mm]; both empty when no point exceeds ``level``. A crack that turns back along ``axis`` (two branches over one
    bin) is averaged into one: the L panel's does not."""
    P = np.asarray(X, float)[:, :2]
    w = np.asarray(om, float)
    hit = w > level
    if not np.any(hit):
        return np.empty(0), np.empty(0)
    main = largest_cluster(P[hit], CLUSTER_REACH * dp)
    a, c, w = P[hit][main, axis], P[hit][main, 1 - axis], w[hit][main]
    k = np.floor((a - a.min()) / dp + 0.5).astype(int)  # bins centred on a lattice's columns
    bins = np.unique(k)
    s = a.min() + bins * dp
    path = np.array([np.average(c[k == b], weights=w[k == b]) for b in bins])
    return s, path


def path_distance(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> tuple[float, float]:
    """(the largest distance across two crack paths over the stretch both cover [mm], that stretch's length [mm]).

    ``a`` and ``b`` are :func:`crack_path` results over the same coordinate; each path is interpolated linearly at
    the other's bins inside the common stretch and the larger of the two largest gaps is taken, so the distance is
    symmetric. (inf, 0) when the paths share no stretch (or one is empty). How much longer one crack is than the
    other is not in this distance: compare the stretches' ends."""
    sa, ca = (np.asarray(v, float) for v in a)
    sb, cb = (np.asarray(v, float) for v in b)
    if sa.size == 0 or sb.size == 0:
        return float("inf"), 0.0
    lo, hi = max(sa.min(), sb.min()), min(sa.max(), sb.max())
    in_a, in_b = (sa >= lo) & (sa <= hi), (sb >= lo) & (sb <= hi)
    if hi < lo or not (np.any(in_a) or np.any(in_b)):
        return float("inf"), 0.0
    gaps = [np.abs(ca[in_a] - np.interp(sa[in_a], sb, cb)), np.abs(cb[in_b] - np.interp(sb[in_b], sa, ca))]
    return float(max(g.max() for g in gaps if g.size)), float(hi - lo)
