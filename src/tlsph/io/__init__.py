"""What a run writes and reads: result.h5 / profile.csv / summary.json, particles.vtkhdf and checkpoint.h5."""
