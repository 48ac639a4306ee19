"""Figures: the paper's plots and the views of run folders (`tlsph view`, `tlsph compare`)."""
