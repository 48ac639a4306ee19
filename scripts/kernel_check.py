"""Check that an optimisation of the SPH kernels changes no result beyond round-off (issue 15's bar).

    python scripts/kernel_check.py run SRC OUT        # the elastic set, with the tlsph sources at SRC
    python scripts/kernel_check.py elastic OLD NEW    # elastic: every history series and profile to 1e-9
    python scripts/kernel_check.py damage OLD NEW     # run trees of `tlsph reproduce`: damage runs' energies
                                                      # to 1e-4 relative, thresholded widths within one dp

``run`` executes every config of ELASTIC with ``python -m tlsph run`` and ``PYTHONPATH=SRC``, so the code
before a change (a git worktree of the old commit) and after it run the same way. Differences are relative to
each field's norm over the bar: max |new - old| / max |old| per history series and per profile field (one
output time). Exits 1 when a bar is exceeded; prints the largest difference either way.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

ELASTIC_SET = ["--set", "material.model=elastic"]
# (folder, case, overrides): every boundary treatment and stabilisation term of the SPH operators
ELASTIC = [
    ("1d-201", "sph-1d-201", []),
    ("2d-101", "sph-2d-101", []),
    ("2d-101-free", "sph-2d-101", ["geometry.lateral_motion=free"]),
    ("3d-101", "sph-3d-101", []),
    ("3d-101-free-lower", "sph-3d-101", ["geometry.lateral_motion=free", "geometry.symmetry_planes=lower"]),
    ("3d-101-free-none", "sph-3d-101", ["geometry.lateral_motion=free", "geometry.symmetry_planes=none"]),
    ("3d-101-xsph-wendland-av1", "sph-3d-101", ["solver.xsph=0.5", "solver.kernel=wendland", "solver.av_alpha=1.0",
                                                "solver.av_beta=1.0"]),
    ("3d-101-nostab", "sph-3d-101", ["solver.av_alpha=0", "solver.hourglass=0"]),
    ("3d-201", "sph-3d-201", []),
]
ELASTIC_TOL = 1e-9
ENERGY_TOL = 1e-4
ENERGIES = ("kinetic", "elastic", "dissipated_damage", "dissipated_viscosity", "stabilisation_work",
            "external_work")


def run(src: Path, out: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(src))
    for folder, case, sets in ELASTIC:
        args = [sys.executable, "-m", "tlsph", "run", case, "--quiet", "--out", str(out / folder)]
        for s in ELASTIC_SET[1:] + sets:
            args += ["--set", s]
        subprocess.run(args, env=env, check=True)
        print(f"ran {folder}")


def _arrays(h5: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(h5, "r") as f:
        for k, v in f["history"].items():
            out[f"history/{k}"] = np.asarray(v, float)
        for g in f["profiles"]:
            for k, v in f["profiles"][g].items():
                out[f"profiles/{g}/{k}"] = np.asarray(v, float)
    return out


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return np.inf
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    d = float(np.max(np.abs(a - b))) if a.size else 0.0
    return d / scale if scale > 0 else d


def _zero_scales(a: dict[str, np.ndarray], summary: dict) -> dict[str, float]:
    """Series that vanish in exact arithmetic on an elastic bar (by its symmetry, or with no damage): their values
    are round-off, so a difference is measured against the physical scale of the quantity instead of their own
    norm. Momentum and impulse: 2 K_max / v (the momentum of the bar's kinetic energy at speed v); the crack
    opening: dp; the damage dissipation: the largest external work. The balance error, a small difference of large
    energies (W - K - U - D), is measured against the largest external work too, as an energy of the run."""
    kin = float(np.max(np.abs(a["history/kinetic"])))
    p = 2 * kin / float(summary["v"])
    return {"history/momentum": p, "history/impulse": p, "history/crack_opening": float(summary["dp"]),
            "history/dissipated_damage": float(np.max(np.abs(a["history/external_work"]))),
            "history/balance_error": float(np.max(np.abs(a["history/external_work"])))}


def elastic(old: Path, new: Path) -> int:
    worst = (0.0, "")
    bad = 0
    for folder, _, _ in ELASTIC:
        a, b = _arrays(old / folder / "result.h5"), _arrays(new / folder / "result.h5")
        if set(a) != set(b):
            print(f"{folder}: fields differ: {sorted(set(a) ^ set(b))}")
            bad += 1
            continue
        so = json.loads((old / folder / "summary.json").read_text())
        sn = json.loads((new / folder / "summary.json").read_text())
        if so.get("steps") != sn.get("steps"):
            print(f"{folder}: steps {so.get('steps')} -> {sn.get('steps')}")
            bad += 1
        zero = _zero_scales(a, so)
        rel = {k: (float(np.max(np.abs(a[k] - b[k]))) / zero[k] if k in zero else _rel(a[k], b[k])) for k in a}
        k = max(rel, key=rel.get)
        prof = max((r for r in rel if r.startswith("profiles/")), key=rel.get)
        print(f"{folder}: {len(rel)} fields, largest relative difference {rel[k]:.2e} ({k}); profiles "
              f"{rel[prof]:.2e} ({prof})")
        if rel[k] > worst[0]:
            worst = (rel[k], f"{folder} {k}")
        bad += rel[k] > ELASTIC_TOL
    print(f"elastic: largest relative difference {worst[0]:.2e} ({worst[1]}); bar {ELASTIC_TOL:g}; "
          f"{'FAIL' if bad else 'ok'}")
    return 1 if bad else 0


def damage(old: Path, new: Path) -> int:
    """Damage runs of a reproduction: energies (history) to 1e-4 relative to each energy's largest value, and
    every ``width*`` of the summary within one particle spacing."""
    bad = n = 0
    worst_e = (0.0, "")
    worst_w = (0.0, "")
    for s in sorted(old.rglob("summary.json")):
        rel_path = s.parent.relative_to(old)
        so = json.loads(s.read_text())
        if so.get("method") != "sph":
            continue
        t = new / rel_path / "summary.json"
        if not t.is_file():
            print(f"{rel_path}: missing in NEW")
            bad += 1
            continue
        sn = json.loads(t.read_text())
        n += 1
        a, b = _arrays(s.parent / "result.h5"), _arrays(t.parent / "result.h5")
        for e in ENERGIES:
            k = f"history/{e}"
            if k in a and k in b:
                m = min(len(a[k]), len(b[k]))
                r = _rel(a[k][:m], b[k][:m])
                if r > worst_e[0]:
                    worst_e = (r, f"{rel_path} {e}")
                if r > ENERGY_TOL:
                    print(f"{rel_path}: {e} differs by {r:.2e} relative")
                    bad += 1
        dp = so.get("dp")
        for key, v in so.items():
            if key.startswith("width") and isinstance(v, (int, float)) and isinstance(sn.get(key), (int, float)):
                d = abs(sn[key] - v)
                if dp and d / dp > worst_w[0]:
                    worst_w = (d / dp, f"{rel_path} {key}")
                if dp and d > dp * (1 + 1e-9):
                    print(f"{rel_path}: {key} {v} -> {sn[key]} (more than dp = {dp})")
                    bad += 1
    print(f"damage: {n} SPH runs; largest energy difference {worst_e[0]:.2e} ({worst_e[1]}), bar {ENERGY_TOL:g}; "
          f"largest width difference {worst_w[0]:.3g} dp ({worst_w[1]}); {'FAIL' if bad else 'ok'}")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) != 3 or argv[0] not in ("run", "elastic", "damage"):
        print(__doc__)
        return 2
    cmd, a, b = argv[0], Path(argv[1]), Path(argv[2])
    if cmd == "run":
        run(a, b)
        return 0
    return elastic(a, b) if cmd == "elastic" else damage(a, b)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
