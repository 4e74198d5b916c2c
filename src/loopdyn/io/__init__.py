"""Files: trajectory and effort CSVs, derivatives of sampled trajectories."""
