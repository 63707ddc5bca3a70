"""Training data: loaders for real datasets and the procedural corpus the demo checkpoint learns from."""
