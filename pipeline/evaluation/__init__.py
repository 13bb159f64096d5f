"""Judging runs: a scenario run against the twin (:mod:`.run`), its metrics from the twin's
ground truth (:mod:`.metrics`), the comfort and safety limits (:mod:`.comfort`) and the
SLAM's consistency (NEES, :mod:`.consistency`). The one place that reads the truth."""
