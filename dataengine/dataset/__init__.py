"""The written dataset: its format and paths (format), the typed reader (meta), video encode and remux,
packing, resume records, LeRobot metadata, the manifest file, statistics and normalisation. What every
reader of a converted dataset goes through; it never runs an episode's pipeline."""
