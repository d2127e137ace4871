"""Robot models (tree abstraction and series-parallel hybrid) and motion generation."""
