# Collision spheres of gripper parallel_wrist_cam, in the gripper frame.
metadata:
  fitter: embodisteer fit-spheres
  seed: 0
  coverage: {gap_p95_m: 0.0077511409437898094, gap_p99_m: 0.010438351753325917, gap_max_m: 0.013840648118648935, covered_frac: 0.5734,
    protrusion_p95_m: 0.004115384080704375, protrusion_max_m: 0.010959879413985213, n_spheres: 14}
  overhang_m: {gripper: 0.01413}
collision_spheres:
  gripper:
  - center: [0.031, 0.0002, 0.0644]
    radius: 0.0331
    pad: 0.0159
  - center: [-0.0151, -0.0081, 0.026]
    radius: 0.0295
    pad: 0.0146
  - center: [-0.0477, -0.0001, 0.1257]
    radius: 0.013
    pad: 0.0159
  - center: [0.0003, 0.0539, 0.0402]
    radius: 0.0198
    pad: 0.012
  - center: [0.0136, 0.0132, 0.0229]
    radius: 0.0266
    pad: 0.0133
  - center: [-0.029, -0.0044, 0.0429]
    radius: 0.0296
    pad: 0.0128
  - center: [0.0475, 0.0001, 0.1269]
    radius: 0.0127
    pad: 0.0158
  - center: [0.0003, -0.0005, 0.0571]
    radius: 0.0322
    pad: 0.0115
  - center: [0.0273, 0.0001, 0.0443]
    radius: 0.0333
    pad: 0.0137
  - center: [-0.0139, 0.0103, 0.0311]
    radius: 0.0346
    pad: 0.0133
  - center: [0.0136, 0.0023, 0.0363]
    radius: 0.0286
    pad: 0.0017
  - center: [0.0145, -0.0123, 0.0214]
    radius: 0.0253
    pad: 0.0138
  - center: [0.0072, 0.0061, 0.0453]
    radius: 0.0299
    pad: 0.0089
  - center: [-0.0298, 0.0003, 0.0626]
    radius: 0.0337
    pad: 0.0157
