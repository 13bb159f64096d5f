"""What runs against the twin, as on the real chair (paper Fig. 1), and the lab tools
around it. One subpackage per stage of the paper and per tool; imports go only downward
(``twin`` → ``identification`` → ``pipeline``; inside, kernels → stages → loop →
evaluation → sweeps, view → cli, bench)::

    perception/   §II-B  lines, corners (features), doorways (doorway), CARMEN logs (carmen)
    slam/         §II-D  the sequential EKF with the doorway in its state (ekf);
                         encoder dead reckoning as a baseline (odometry)
    planning/     §II-C  frontier points, Δd = 0.2 m (frontier); C² spline, time law
                         (trajectory)
    control.py    §II-E  the switching adaptive trajectory-tracking controller
    loop.py       Fig. 1 the pipeline stepped once per period (DoorCrossing)
    evaluation/          running a scenario (run), metrics, comfort limits, NEES
    sweeps/              gains files, the pool/Dask runner, the verdict, replay files
    view/                meshcat live and recorded, matplotlib pictures
    cli/                 the ``wheelchair-twin`` command, one module per subcommand
    bench/               ``wheelchair-twin bench``
    kernels.py           the numba decorator of the per-scan kernels; warmup.py compiles them

Nothing in the stages imports mujoco or reads ground truth; they are fed plain dataclasses.
Only ``evaluation`` (metrics, NEES) and the views read the twin's truth, after the fact.
"""
