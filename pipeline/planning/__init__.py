"""Path planning (paper §II-C, Algorithm 1): frontier-point nodes every Δd = 0.2 m with the
angle-windowed search (:mod:`.frontier`), joined by a C² spline with a comfort-limited time
law (:mod:`.trajectory`)."""
