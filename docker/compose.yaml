# plant, road and controller as separate services over UDPv4 (each in its own
# container, so shared memory and data-sharing are not available between them).
# The XML QoS profiles are mounted read-only from the repository and named by
# QCAR_PROFILES, so editing idl/qcar_profiles.xml needs no rebuild.
#   docker compose -f docker/compose.yaml up --build
# Signals land in ./docker/out/signals.csv (the plant writes them at the end).
x-qcar: &qcar
  image: qcar:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    QCAR_PROFILES: /etc/qcar/qcar_profiles.xml
  volumes:
    - ../idl/qcar_profiles.xml:/etc/qcar/qcar_profiles.xml:ro
  networks: [qcar]
  init: true            # forwards SIGTERM on `docker compose down`
  stop_grace_period: 5s

services:
  road:
    <<: *qcar
    command: ["qcar-road", "--road", "step", "--domain", "42", "--transport", "udp", "--qos", "lockstep"]
  controller:
    <<: *qcar
    command: ["qcar-controller", "--law", "pa", "--strength", "10", "--domain", "42", "--transport", "udp",
              "--qos", "lockstep"]
  plant:
    <<: *qcar
    depends_on: [road, controller]
    volumes:
      - ../idl/qcar_profiles.xml:/etc/qcar/qcar_profiles.xml:ro
      - ./out:/out
    command: ["qcar-plant", "--mode", "active", "--domain", "42", "--transport", "udp", "--lockstep",
              "--duration", "15", "--out", "/out/signals.csv", "--summary", "/out/plant-summary.json"]
  # recorder: added once qcar-recorder exists (records qcar/state and qcar/measurement to MCAP).

networks:
  qcar: {}
