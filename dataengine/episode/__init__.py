"""One episode, from a contract: the reader requests (sources), resampling onto the control grid (sync),
canonicalisation into the 80-D state and action, and the Tier 0-3 decision with its detectors (tiers,
consistency, stale, scales, saturation), findings and slot names. `pipeline.process` runs it all."""
