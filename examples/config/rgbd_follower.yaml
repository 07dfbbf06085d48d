%YAML:1.0
---
# rgbd_follower's options with their shipped defaults (rgbd_follower --config FILE).
# Keys are the option names with '_' for '-'; the command line wins over this file. Keys of
# options that do not apply to the command run are ignored.
source: "sim"                # sim or recorded:DIR
out: "rgbd_follower_out"     # CSV log and plots
seed: 1                      # simulation seed
resolution: "640x480"        # 640x480, 320x240 or 160x120
stdin: false                 # typed commands (sample, follow, stop, status, quit)
