"""The 20 Hz control loop that alone commands the robot, its modes and the safety supervisor."""
