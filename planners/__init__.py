"""GAT and its baselines: pure planning on plain data, never an environment."""
