%YAML:1.0
---
# The camermera_matrix: !!opencv-matrix
   rows: 3
a e-02,
       -1.0817s stay in ¶ÿÿš–ge., 0. ]
