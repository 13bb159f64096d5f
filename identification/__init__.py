"""θ1…θ6 of the wheelchair's dynamic model from logs (CSV, ROS bags), with intervals."""

#: Default time limit of ``identify`` (s); here so that the CLI's parser needs no imports.
MAX_SECONDS = 600.0
