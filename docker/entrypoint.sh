#!/bin/bash
# Source ROS 2 Jazzy and the workspace overlay, keep DDS on loopback UDP unless the user
# chose (nftsmc_ros.discovery), then run the command.
set -e
. /opt/ros/jazzy/setup.bash
. /ws/install/setup.bash
eval "$(python3 -m nftsmc_ros.discovery)"
exec "$@"
