# The NFTSMC stack on the official ROS 2 Jazzy base image.
#
#   docker build -f docker/Dockerfile -t nftsmc .          (from the repository root)
#   docker run --rm -it nftsmc                              (Example 1, realtime, ros2 launch)
#   docker run --rm -it nftsmc ros2 launch nftsmc_bringup nftsmc.launch.py example:=2
#   docker run --rm -it -v "$PWD/out:/out" nftsmc ros2 run nftsmc_bringup nftsmc run --out /out/run
#
# Not built here: the development machine has no Docker engine (see docs/docker.md).
FROM ros:jazzy-ros-base

# The Python dependencies of package.xml, as Ubuntu packages (what rosdep would install),
# then what rosdep cannot pin or has no key for: requirements-jazzy.txt, as README's
# sourced-Jazzy path installs it.
COPY requirements-jazzy.txt /tmp/requirements-jazzy.txt
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
       python3-numpy python3-matplotlib python3-yaml python3-aiohttp python3-pip \
    && rm -rf /var/lib/apt/lists/* \
    && pip3 install --no-cache-dir --break-system-packages -r /tmp/requirements-jazzy.txt

WORKDIR /ws
COPY src/ src/
RUN . /opt/ros/jazzy/setup.sh && colcon build --event-handlers console_cohesion-

# Discovery stays inside the container, over loopback UDP, unless the user chose a range or
# transport (compose does, on its own internal network): the entrypoint exports what
# nftsmc_ros.discovery prints, so the ros2 tools in the container match the nodes.
COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "nftsmc_bringup", "nftsmc.launch.py"]
