"""Localisation (paper §II-D): the sequential EKF SLAM with lines, corners and the doorway
in its state and a secondary map of segment endpoints (:mod:`.ekf`), and encoder dead
reckoning as a baseline (:mod:`.odometry`)."""
