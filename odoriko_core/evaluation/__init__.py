"""Metrics: motion quality, shape awareness and the biomechanical measures of the paper's appendix."""
