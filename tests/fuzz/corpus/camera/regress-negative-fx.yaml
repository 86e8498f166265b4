image_width: 640
image_height: 480
camera_matrix:
  data: [-500, 0, 320, 0, 500, 240, 0, 0, 1]
