%YAML:1.0
---
# stereo_follower's options with their shipped defaults (stereo_follower --config FILE).
# Keys are the option names with '_' for '-'; the command line wins over this file. Keys of
# options that do not apply to the command run are ignored.
source: "sim"                # the driver set
out: "stereo_follower_out"   # CSV logs, plots and LUTs
lut_dir: "stereo_follower_out"  # calibrate writes and follow reads the LUTs here
seed: 1                      # simulation seed
grid_step: 10                # LUT data-collection grid (px), paper 1's footnote 1
frames: 50                   # frames per Table I distance
lost_policy: "stop"          # stop (the paper) or search
