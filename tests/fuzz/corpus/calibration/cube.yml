%YAML:1.0
---
# The camera of ViSP's mbt/cube recording: px, py, u0, v0 from mbt/cube.xml (no distortion
# model there). The images stay in Debian's visp-images-data (GPL-2); only these numbers are here.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 547.7367575, 0., 338.7036994, 0., 542.0744058, 234.5083345, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
