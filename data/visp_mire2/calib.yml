%YAML:1.0
---
# The camera of ViSP's mire-2 recording, fitted to its images by
# scripts/derive_mire2.py (ViSP ships none): square pixels, principal point at the
# image centre, no distortion. The images stay in Debian's visp-images-data (GPL-2);
# only these numbers are here.
image_width: 384
image_height: 288
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 585.4347, 0., 192.0, 0., 585.4347, 144.0, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
