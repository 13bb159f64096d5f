"""θ1…θ6 of the wheelchair's dynamic model from logs (CSV, ROS 2 MCAP), with casadi."""
