"""Integration of the full model: compiled kernels and the mission phases."""
