# The paper's pretraining corpus (Section 5: 5,166 h, 12 datasets, 51 subsets, 17 embodiments), as far as
# its sources have shipped contracts: `dataengine corpus build contracts/corpora/mmabc.yaml` once each
# source below is downloaded under `sources`. Mixture: the paper's h^0.4 duration weighting with every
# profile's probability capped at 0.2 (Eq. 3), which needs five profiles or more.
#
# Contracts so far (contracts/corpus/, each tested on a replica: `dataengine synth OUT --dataset NAME`):
#   ABC-130k (LeRobot v3.0 port), DROID 1.0.1 (LeRobot v3.0 port), RoboCOIN (the early realman release
#   and the current release's Split ALOHA tasks, at 30 and at 50 fps),
#   InternData-A1 (the simulated Franka, Genie-1, Lift2 and split ALOHA, and the real Genie-1),
#   BEHAVIOR-1K 2025 and 2026 (tag v3.0),
#   HIW-500, Galaxea Open-World, AgiBot World 2026 (every unpacked shard, each read by its own index
#   map), AgiBot World Beta (HDF5 with sidecar videos and task JSON), RealSource World (every task
#   folder), Hy-Embodied (Lance tables, the [lance] extra), and MM-30 (self-collected;
#   contracts/mm30_dual_piper.yaml).
# Each source once: ABC-130k's raw MCAP (../corpus/abc130k_raw_mcap.yaml) and DROID's RLDS release
# (../corpus/droid_rlds.yaml) give the same canonical data as the ports listed here; use one or the other.
# Not yet: RoboCOIN's other platforms (one contract each, `extends` the nearest).
#   See ../../../shared/CORPUS-SOURCES.md §13.
name: mmabc
output: ../../build/mmabc_corpus   # relative to this file
profiles:
  - {contract: ../corpus/abc130k_lerobot_v30.yaml, sources: [../../data/abc_130k_v3_train]}
  - {contract: ../corpus/droid_lerobot_v30.yaml, sources: [../../data/droid_1.0.1]}
  - {contract: ../corpus/robocoin_realman_v21_early.yaml, sources: [../../data/robocoin_realman]}
  - {contract: ../corpus/robocoin_split_aloha_v21.yaml, sources: ["../../data/robocoin/Split_aloha_*"]}
  - {contract: ../corpus/robocoin_split_aloha_50fps_v21.yaml, sources: ["../../data/robocoin_50fps/Split_aloha_*"]}
  - {contract: ../corpus/interndata_a1_franka_v21.yaml, sources: [../../data/interndata_a1_franka]}
  - {contract: ../corpus/interndata_a1_genie1_v21.yaml, sources: [../../data/interndata_a1_genie1]}
  - {contract: ../corpus/interndata_a1_lift2_v21.yaml, sources: [../../data/interndata_a1_lift2]}
  - {contract: ../corpus/interndata_a1_split_aloha_v21.yaml, sources: [../../data/interndata_a1_split_aloha]}
  - {contract: ../corpus/interndata_a1_real_genie1_v21.yaml, sources: [../../data/interndata_a1_real_genie1]}
  - {contract: ../corpus/behavior_1k_2025_v21.yaml, sources: [../../data/behavior_2025_challenge_demos]}
  - {contract: ../corpus/behavior_1k_2026_v30.yaml, sources: [../../data/behavior_2026_challenge_demos]}
  - {contract: ../corpus/hiw500_lerobot_v30.yaml, sources: [../../data/hiw500_lerobot]}
  - {contract: ../corpus/galaxea_open_world_v21.yaml, sources: [../../data/open_galaxea_task]}
  - {contract: ../corpus/agibot_world_2026_v21.yaml, sources: ["../../data/agibot_world_2026/*/*/task_*/*_*"]}
  - {contract: ../corpus/agibot_world_beta_h5.yaml, sources: ["../../data/agibot_world_beta/proprio_stats/*/*/proprio_stats.h5"]}
  - {contract: ../corpus/realsource_world_v21.yaml, sources: ["../../data/realsource_world/*"]}
  - {contract: ../corpus/hy_embodied_lance.yaml, sources: ["../../data/hy_embodied/table_*"]}
  - {contract: ../mm30_dual_piper.yaml, sources: [../../data/mm30]}
mixture: {alpha: 0.4, cap: 0.2}
packing: {data_file_mb: 100, video_file_mb: 500}
executor: {kind: ray, workers: 16}
