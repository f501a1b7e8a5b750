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
# and the recorder's, the tuner's and the dashboard's PyPI-only ones (no rosdep keys, or
# an older Ubuntu package), pinned as in requirements.txt.
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
       python3-numpy python3-matplotlib python3-yaml python3-pip \
    && rm -rf /var/lib/apt/lists/* \
    && pip3 install --no-cache-dir --break-system-packages \
       rosbags==0.11.9 mcap==1.6.0 mcap-ros2-support==0.6.0 \
       optuna==5.0.0 cmaes==0.13.1 dask==2026.8.0 distributed==2026.8.0 \
       aiohttp==3.14.5 aiohappyeyeballs==2.7.1 aiosignal==1.4.0 attrs==26.1.0 \
       frozenlist==1.8.0 multidict==7.2.1 propcache==0.5.4 yarl==1.25.1 idna==3.22

WORKDIR /ws
COPY src/ src/
RUN . /opt/ros/jazzy/setup.sh && colcon build --event-handlers console_cohesion-

# Discovery stays inside the container unless the user opts out (compose does, on its
# own internal network).
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "nftsmc_bringup", "nftsmc.launch.py"]
