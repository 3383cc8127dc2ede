# `[run] discovery = "server"` in containers: the Fast DDS Discovery Server on
# a service of its own, every qcar process its client (multicast not needed).
#   docker compose -f docker/compose.yaml -f docker/compose.server.yaml up --build \
#     --abort-on-container-exit --exit-code-from plant
# Fast DDS 2.9 turns every participant whose discovery is SIMPLE (all of
# qcar's profiles) into a CLIENT of the servers listed in ROS_DISCOVERY_SERVER
# (server id 0 is the first entry), the same settings `qcar run` writes into
# its per-run profile copy (qcar/idl/discovery.h) on the namespace hosts.
x-server-env: &server-env
  ROS_DISCOVERY_SERVER: "10.231.0.10:11811"
  QCAR_PROFILES: /etc/qcar/qcar_profiles.xml

services:
  discovery:
    image: qcar:latest
    networks: {qcar: {ipv4_address: 10.231.0.10}}
    init: true
    command: ["fast-discovery-server", "-i", "0", "-l", "10.231.0.10", "-p", "11811"]
  road:
    environment: *server-env
    depends_on: [discovery]
  controller:
    environment: *server-env
    depends_on: [discovery]
  recorder:
    environment: *server-env
    depends_on: [discovery]
  plant:
    environment: *server-env
