"""pickbench: vision-based picking in pybullet, as one reproducible pipeline."""
