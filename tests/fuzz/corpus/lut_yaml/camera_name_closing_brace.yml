%YAML:1.0
---
format: "pfollow.ptu_lut"
version: 1
camera_name:}"left"
image_width: 40
image_height: 30
grid_step_px: 30
reference_pan_rad: 1.0e-02
reference_tilt_rad: -2.0e-03
delta_pan_rad: !!opencv-matrix
   rows: 2
   cols: 3
   dt: d
   data: [ 1.0e-02, 0., -1.0e-02, 1.0e-02, 0., -1.0e-02 ]
delta_tilt_rad: !!opencv-matrix
   rows: 2
   cols: 3
   dt: d
   data: [ -5.0e-03, -5.0e-02, -5.0e-03, 5.0e-03, 5.0e-03, 5.0e-03 ]
measured: !!opencv-matrix
   rows: 2
   cols: 3
   dt: u
   data: [ 1, 1, 0, 1, 1, 1 ]
