"""The ROS robot backend: the console as a ROS client of the Dry-AIREC (rosbridge or DDS) by a robot profile."""
