"""The nonlocal objectivity study has one plan: the bars docs/nonlocal.md runs in memory are the physics of the run
folders a reproduction's report reads (the same config hash), and the docs' table shows meshes of that plan."""

from __future__ import annotations

from tlsph.paper import nonlocal_study as ns
from tlsph.plan.paper import NONLOCAL_MESHES, OBJECTIVITY_LENGTHS, OBJECTIVITY_LOCAL_MESHES


def test_the_docs_run_the_reproductions_bars():
    for ell in OBJECTIVITY_LENGTHS:
        for n in NONLOCAL_MESHES:
            assert ns.memory_bar(n, ell).hash == ns.nonlocal_bar(n, ell).hash, (n, ell)
    for n in OBJECTIVITY_LOCAL_MESHES:
        assert ns.memory_bar(n, None).hash == ns.local_bar(n).hash, n


def test_the_docs_table_is_a_part_of_the_plan():
    for ell in OBJECTIVITY_LENGTHS:
        meshes = ns.doc_meshes(ell)
        assert len(meshes) >= 3 and set(meshes) <= set(NONLOCAL_MESHES) <= set(OBJECTIVITY_LOCAL_MESHES)
    assert ns.doc_meshes(5.0) == NONLOCAL_MESHES and ns.doc_meshes(2.5) == NONLOCAL_MESHES[1:]
