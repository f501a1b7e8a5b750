# One service per node, on a private network with no route out.
#
#   docker compose -f docker/compose.yaml up --build
#   docker compose -f docker/compose.yaml run --rm tune param set controller kappa=2
#
# EXAMPLE=2 docker compose -f docker/compose.yaml up   loads config/example2.yaml.
# RATE_HZ=1000.0 docker compose -f docker/compose.yaml up  the paper's 1 ms (default: the
# main job's 750 Hz, nftsmc_bringup.api.loop.REALTIME_RATE_HZ; a double: with no decimal
# point the nodes refuse it as an integer).
# Not run here: the development machine has no Docker engine (see docs/docker.md).
x-node: &node
  image: nftsmc
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-0}"
    # containers are separate hosts: discover on the (internal) subnet only
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
  networks: [loop]
  init: true
  stop_signal: SIGINT
  stop_grace_period: 2s

x-params: &params /ws/install/nftsmc_bringup/share/nftsmc_bringup/config/example${EXAMPLE:-1}.yaml

services:
  observer:
    <<: *node
    command: [ros2, run, nftsmc_observer, observer_node, --ros-args, --params-file, *params,
              -p, "rate_hz:=${RATE_HZ:-750.0}"]
  controller:
    <<: *node
    command: [ros2, run, nftsmc_controller, controller_node, --ros-args, --params-file, *params,
              -p, "rate_hz:=${RATE_HZ:-750.0}"]
  recorder:
    <<: *node
    # bags land in docker/bags/ on the host, one rosbag2_<date>-<time> folder a run
    working_dir: /bags
    volumes: ["./bags:/bags"]
    command: [ros2, run, nftsmc_recorder, recorder_node]
    stop_grace_period: 15s      # it writes what is queued and closes the bag
  plant:
    <<: *node
    depends_on: [observer, controller, recorder]
    command: [ros2, run, nftsmc_plant, plant_node, --ros-args, --params-file, *params,
              -p, "rate_hz:=${RATE_HZ:-750.0}", -p, wait_for_subscribers:=3]
  loop:
    # composed mode instead of the three services above (docs/reliability.md):
    #   docker compose -f docker/compose.yaml --profile composed up recorder loop
    <<: *node
    profiles: [composed]
    depends_on: [recorder]
    command: [ros2, run, nftsmc_bringup, composed, --ros-args, --params-file, *params,
              -p, "rate_hz:=${RATE_HZ:-750.0}", -p, wait_for_subscribers:=3]
  tune:
    <<: *node
    profiles: [tools]
    entrypoint: [/entrypoint.sh, ros2, run, nftsmc_bringup, nftsmc]
    command: [param, list, controller]

networks:
  loop:
    internal: true
