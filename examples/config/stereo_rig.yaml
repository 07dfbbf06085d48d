%YAML:1.0
---
# Paper 1's rig for stereo_follower --source hw --rig FILE (every field but baseline_m has this
# default). The command line's --left-camera, --right-camera, --left-ptu, --right-ptu and --base
# win over the devices named here.
baseline_m: 0.30       # between the two pan axes (paper 1: 30 cm)
forward_m: 0.0         # baseline midpoint ahead of the base origin
height_m: 1.2          # pan axes above the floor
left:
  camera: "/dev/video0"   # 0, /dev/videoN, file:PATH (a video), folder:PATH (images, sorted)
  width: 640              # requested of the device; a device that gives another size is refused
  height: 480
  fps: 30
  ptu: "/dev/ttyUSB0"     # Sony EVI-D100 over VISCA RS-232, or udp:HOST:PORT (VISCA over IP)
  ptu_baud: 9600          # the EVI-D100's rate
  ptu_mode: "evi-d100"    # evi-d100 (14.4 counts per degree) or d30 (D30-compatible positions)
  ptu_framing: "header"   # udp only: header (Sony's 8-byte header) or raw
  ptu_address: 1          # on the RS-232 daisy chain, 1..7
right:
  camera: "/dev/video1"
  width: 640
  height: 480
  fps: 30
  ptu: "/dev/ttyUSB1"
  ptu_baud: 9600
  ptu_mode: "evi-d100"
  ptu_framing: "header"
  ptu_address: 1
base:
  device: "/dev/ttyUSB2"  # the duty + encoder base (examples/drivers/duty_base.hpp)
  baud: 115200
  track_width_m: 0.40
  watchdog_ms: 300        # the base firmware's command watchdog
