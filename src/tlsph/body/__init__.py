"""Bodies: the reference geometry a solver discretises (the bar's particle lattices, its symmetry-plane images and
its FE meshes today). Units: mm."""
