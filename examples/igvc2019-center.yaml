# The camera rig of RoboJackets' robot "Jessii" at IGVC 2019 (../shared/data/camera/igvc2019-center):
# one centre camera, calibrated in the ROS camera_info layout, 0.216 m ahead of the axle,
# 1.435 m above the ground, pitched 24 deg down. Use it as
#   navigator decide --scan SCAN --camera-config examples/igvc2019-center.yaml --image FRAME.png
# A relative calibration_file is taken relative to this file's folder.
cameras:
  left:
    camera_id: center
    calibration_file: ../../shared/data/camera/igvc2019-center/calibration/usb_cam_center_2019-06-07.yaml
    mount:
      x: 0.216
      y: 0.0
      z: 1.435
      pitch_deg: 24.0
      yaw_deg: 0.0
  right:
    enabled: false
