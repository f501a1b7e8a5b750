#!/bin/bash
# Source ROS 2 Jazzy and the workspace overlay, then run the command.
set -e
. /opt/ros/jazzy/setup.bash
. /ws/install/setup.bash
exec "$@"
