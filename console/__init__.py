"""Operator console for the Dry-AIREC sock-dressing robot.

Layers, top to bottom; a module imports only from layers below it:

    ui/          viser server, one file per panel; posts intents, reads snapshots
    control/     the 20 Hz loop that owns the robot; modes; safety supervisor
    policy/      the paper's model, training, online runner
    perception/  segmenters, depth, masked depth, cameras
    data/        crash-safe episodes, LeRobot v3 export
    trials/      participants, trials, statistics, reports
    sim/         the simulated robot backend: foot, sock, renderer, judge, scripted expert
    robot/       URDF, kinematics, IK, teleop mapping, the Robot interface

Nothing below ``ui/`` imports viser; nothing below the CLI imports ``sim/`` except ``sim/`` itself.
``cli.py`` is the one place that chooses and wires backends.
"""

__version__ = "0.1.0"
