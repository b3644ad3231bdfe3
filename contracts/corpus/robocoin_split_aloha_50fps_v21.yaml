# RoboCOIN (BAAI / FlagOpen), current release, the Split ALOHA subsets recorded at 50 fps (some AgileX
# split subsets, ../shared/CORPUS-SOURCES.md §2 [D, their info.json]): the 30 fps contract beside it with
# only what differs. Replica: `dataengine synth OUT --dataset robocoin_split_aloha_50fps`.
#
# Everything else, and what to check on the real data first, is robocoin_split_aloha_v21.yaml's. Choose the
# contract by each subset's meta/info.json `fps`: a 50 fps subset read by the 30 fps contract is resampled
# to 30 Hz (the plan says so in a note), this one keeps its 50 Hz.
extends: robocoin_split_aloha_v21.yaml
name: robocoin_split_aloha_50fps
description: RoboCOIN current release, Split ALOHA subsets at 50 fps (two AgileX Piper arms), absolute joint targets.
source:
  files: ["robocoin/Split_aloha_50fps_*"]  # the 50 fps subsets of your download; or pass them to `dataengine convert`
  control_hz: 50
