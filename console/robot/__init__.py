"""Robot description, kinematics, IK, teleop mapping, and the Robot interface backends implement."""
