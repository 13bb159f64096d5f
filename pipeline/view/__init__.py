"""Watch a run in the browser (meshcat, live or recorded as one HTML file) and draw it
with matplotlib.

The scene (room, people, chair) comes from the MuJoCo model
(:mod:`wheelchair_twin.twin.meshcat_scene`); on top of it, each in its own meshcat path so
that it can be toggled in the viewer's "Scene" controls, the overlays of what the pipeline
sees and believes (:mod:`.overlays`)::

    overlays/laser              laser hit points (chair frame, moves with the chair)
    overlays/features/segments  extracted line segments      (chair frame)
    overlays/features/corners   extracted corners            (chair frame)
    overlays/slam/walls         secondary-map wall segments  (SLAM map, in the world)
    overlays/slam/corners       map corners
    overlays/slam/door          the doorway's middle point
    overlays/slam/ellipses      2-σ ellipses of the doorway, the corners and the pose
    overlays/slam/pose          the estimated chair pose (a triad)
    overlays/path/estimated     the estimated path of the axle centre
    overlays/path/true          the true path (the one overlay drawn from the twin's truth)
    overlays/plan/nodes         the planner's nodes
    overlays/plan/spline        the planned spline

Modules: :mod:`.live` (a run served live), :mod:`.recorder` (a run as one HTML file),
:mod:`.server` (the meshcat server subprocess), :mod:`.camera`, :mod:`.plot_run` (a run
from above, matplotlib), :mod:`.plot_scan` (one laser scan with its features and doors).
"""
