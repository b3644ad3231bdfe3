# A corpus of two real fixtures in ../shared/data: a single-arm Panda (robosuite Lift, HDF5) and a
# mobile base (Husky odometry, ROS 1 bag). `dataengine corpus build contracts/corpora/fixtures.yaml`
name: fixtures
output: ../../build/corpus_fixtures   # relative to this file
profiles:
  - contract: ../robosuite_lift_panda.yaml
  - contract: ../husky_base_odometry.yaml
mixture: {alpha: 0.4, cap: 0.6}    # two profiles: a cap below 0.5 is infeasible
packing: {data_file_mb: 100, video_file_mb: 500}
video: {preset: 10}              # SVT-AV1 preset of every profile's encodes (a change rebuilds them)
executor: {kind: local, workers: 2}
