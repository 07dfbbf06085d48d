%YAML:1.0
---
# rgbd_follower's options with their shipped defaults (rgbd_follower --config FILE).
# Keys are the option names with '_' for '-'; the command line wins over this file. Keys of
# options that do not apply to the command run are ignored.
source: "sim"                # sim, recorded:DIR or freenect[:N] (Kinect v1 N via libfreenect)
# rig: "examples/config/rig.yaml"  # the robot's rig file (needed by --source freenect)
# base: "/dev/ttyACM0"             # with freenect: the H<pos># base (default: the rig's; none: no base)
out: "rgbd_follower_out"     # CSV log and plots
seed: 1                      # simulation seed
resolution: "640x480"        # 640x480, 320x240 or 160x120
# typed commands (sample, follow, stop, status, quit); cv::FileStorage keeps a comment after an
# unquoted value as part of it, so this one stands above its key
stdin: false
