# camera.yaml for the twin's overhead camera (640x480, 0.971 m above the workspace centre),
# with colour thresholds from `bt-gasket calibrate-colours` and four landmark discs.
# Written by `bt-gasket perceive --twin ... --save-camera`, then calibrate-colours; read by
# `bt-gasket perceive IMAGE --camera examples/camera.yaml` and by the UR5 backend's camera.
width: 640
height: 480
K:                      # pinhole intrinsics, px (OpenCV convention)
- [609.275, 0.0, 319.5]
- [0.0, 609.275, 239.5]
- [0.0, 0.0, 1.0]
cam_to_world:           # camera pose in the world, OpenCV axes (x right, y down, z forward)
- [1.0, 0.0, 0.0, 0.0]
- [0.0, -1.0, 0.0, 0.0]
- [0.0, 0.0, -1.0, 0.971]
- [0.0, 0.0, 0.0, 1.0]
homography: null        # or a 3x3 pixel -> table map from `bt-gasket calibrate points.csv`
table_z: 0.0
colours:                # perception's SegmentationParams; leave out to measure every frame
  blur: 5
  table_hue: [33, 93]   # OpenCV hue 0-180, the table's band
  table_min_s: 77
  table_min_v: 44
  gasket_max_s: 28      # a JPEG at quality 40: the rope reads S 16-21, not 3
  gasket_min_v: 112
  channel_max_v: 43
  white_balance: [1.0, 1.0, 1.0]   # R, G, B gains that make the rope white again
  edge_gray_max: 70
  canny: [100, 255]
  edge_dilate: 3
landmarks:              # fixed discs on the table (metres): a moved camera is refused
- {x: -0.40, y: 0.27, diameter: 0.02}
- {x: 0.40, y: 0.27, diameter: 0.02}
- {x: 0.40, y: -0.27, diameter: 0.02}
- {x: -0.40, y: -0.27, diameter: 0.02}
