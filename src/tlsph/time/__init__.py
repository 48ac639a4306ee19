"""Time integration that knows no physics: the State value, the central-difference step, the energy ledger, the
schedule of output times and the run loop. Times in s, energies in mJ."""
