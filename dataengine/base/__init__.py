"""Plumbing every stage uses: errors, crash-safe writes (atomic), optional extras, paths, YAML, console
output, parquet reading and the executors that run work units. Imports nothing else of the engine."""
