%YAML:1.0
---
# The camera of ViSP's cube/ recording (a black cube with white dots on printed comics): px = py
# = 600, u0 = 192, v0 = 144, as ViSP's poseVirtualVS example uses them (no distortion model).
# The images stay in Debian's visp-images-data (GPL-2); only these numbers are here.
image_width: 384
image_height: 288
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 600., 0., 192., 0., 600., 144., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
