"""The problem a run solves, built from a validated config once: plain frozen parameters, the exact solution, the
measures of a result (one definition each) and the observers that watch a run."""
