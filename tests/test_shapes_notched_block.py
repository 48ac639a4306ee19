"""The 3D shape ``notched_block`` (tlsph.body.shapes.notched_block): the notched rectangle extruded through a
thickness in gmsh tetrahedra, every cell right-handed, its volume, its seven named faces covering the boundary once
each and lying where their names say, the refinement at the notch tips' edges, a config building it into a tet4
FE body, bad parameters refused naming ``body.<parameter>``."""

from __future__ import annotations

import numpy as np
import pytest

from test_shapes_3d import _area, _boundary_faces, _volumes
from tlsph.body import shapes as S
from tlsph.config import load_config
from tlsph.errors import InputError
from tlsph.plan.cases import NOTCHED_BLOCK
from tlsph.problem.build import build

W, H, T, ND, NW = 40.0, 20.0, 6.0, 10.0, 2.0


@pytest.fixture(scope="module", params=[1, 2])
def block(request):
    return request.param, S.notched_block(W, H, T, ND, NW, size=3.0, notches=request.param, tip_size=0.75)


def test_notched_block_volume_faces_and_orientation(block):
    notches, b = block
    assert b.dim == 3 and b.cell_type == "tetra"
    V = _volumes(b)  # (the tet4 operators refuse an inverted cell)
    assert np.all(V > 0)
    assert V.sum() == pytest.approx((W * H - notches * ND * NW) * T, rel=1e-12)
    faces = ("bottom", "top", "left", "right", "notch", "back", "front")
    assert sorted(b.facet_sets) == sorted(faces)
    named = [tuple(r) for name in faces for r in np.sort(np.asarray(b.facet_sets[name]), axis=1)]
    assert len(named) == len(set(named)) and set(named) == _boundary_faces(b)
    P = b.points
    lo, hi = H / 2 - NW / 2, H / 2 + NW / 2
    on = {name: P[np.unique(np.asarray(b.facet_sets[name]))] for name in faces}
    np.testing.assert_allclose(on["bottom"][:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(on["top"][:, 1], H, atol=1e-9)
    np.testing.assert_allclose(on["back"][:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(on["front"][:, 2], T, atol=1e-9)
    np.testing.assert_allclose(on["left"][:, 0], 0.0, atol=1e-9)
    assert np.all((on["left"][:, 1] <= lo + 1e-9) | (on["left"][:, 1] >= hi - 1e-9))  # above and below the notch
    assert np.all((on["notch"][:, 1] >= lo - 1e-9) & (on["notch"][:, 1] <= hi + 1e-9))
    assert _area(b, "back") == pytest.approx(W * H - notches * ND * NW, rel=1e-12)
    assert _area(b, "notch") == pytest.approx(notches * (2 * ND + NW) * T, rel=1e-12)
    assert _area(b, "right") == pytest.approx((H - (NW if notches == 2 else 0.0)) * T, rel=1e-12)


def test_notched_block_is_refined_at_the_notch_tips(block):
    notches, b = block
    centres = b.points[b.cells].mean(axis=1)
    edge = np.cbrt(6 * np.sqrt(2) * _volumes(b))  # a regular tetrahedron's edge of the same volume
    tips = [ND] + ([W - ND] if notches == 2 else [])
    tip = np.min([np.hypot(centres[:, 0] - x, centres[:, 1] - H / 2) for x in tips], axis=0)
    near, far = edge[tip < 1.5], edge[tip > 12.0]
    assert np.median(near) < 0.5 * np.median(far)  # 0.75 mm at the tips, 3 mm away
    # the estimate that guards the cell limit bounds the count it guards
    est = S.estimated_tets((W * H - notches * ND * NW) * T, 3.0, [(T, 0.75)] * (2 * notches))
    assert len(b.cells) < est


def test_the_notched_block_case_builds_a_tet4_body():
    cfg = load_config("notched-block-fe-tet4")
    assert cfg.body.parameters == NOTCHED_BLOCK
    p = build(cfg)
    assert p.body.body.dim == 3 and p.body.body.cell_type == "tetra"
    assert {"bottom", "top"} <= set(p.body.body.facet_sets)


@pytest.mark.parametrize("params,key,words", [
    ({"notch_depth": W}, "body.notch_depth", "less than the width"),
    ({"notches": 2, "notch_depth": W / 2}, "body.notch_depth", "half the width"),
    ({"notch_width": H}, "body.notch_width", "less than the height"),
    ({"notches": 3}, "body.notches", "1 (the left edge) or 2"),
    ({"thickness": -1.0}, "body.thickness", ""),
    ({"size": 0.02}, "body.size", "give a size of at least"),
    ({"tip_size": 0.001}, "body.tip_size", "more than a shape may have"),
])
def test_bad_notched_block_parameters_are_refused_naming_the_key(params, key, words):
    args = {"width": W, "height": H, "thickness": T, "notch_depth": ND, "notch_width": NW, "size": 3.0, **params}
    with pytest.raises(InputError) as e:
        S.notched_block(**args)
    assert e.value.key == key and words in str(e.value)
