%YAML:1.0
---
# A robot's rig for rgbd_follower --rig FILE (examples/common/rig_file.hpp): where the Kinect sits on
# the base and which devices to open. Every field is required. --source and --base on the command
# line win over the devices named here.
sensor:
  device: "freenect:0"     # libfreenect device 0
  mount_height_m: 1.20     # optical centre above the floor
  pitch_deg: 0.0           # positive looks down; `rgbd_follower check` compares the accelerometer's
  x_m: 0.10                # sensor to base offset in the base frame (x forward, y left)
  y_m: 0.0
  tilt_motor_deg: "none"   # a number (-27 to 27, positive down) commands the tilt motor at start
base:
  device: "/dev/ttyACM0"   # the H<pos># steering base (Arduino)
  baud: 9600
  track_width_m: 0.40
  watchdog_ms: 500         # the firmware's command watchdog
