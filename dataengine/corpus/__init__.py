"""The written dataset: its format on disk (`format`), the typed reader every engine module goes through
(`meta.DatasetMeta`), and the pieces of pass 2 that produce it: video encoding and stream copy (`video`),
one episode's staged files (`episode_writer`), done and final records (`resume`), packing staged episodes
into LeRobot-v3 files (`packing`) and the LeRobot metadata (`lerobot_meta`). The validator keeps its own
reader on purpose and imports none of this."""
