# plant, road, controller and recorder as separate services over UDPv4 (the
# containers' counterpart of `qcar run --hosts netns`: one host per process) (each in its own
# container, so shared memory and data-sharing are not available between them).
# The XML QoS profiles are mounted read-only from the repository and named by
# QCAR_PROFILES, so editing idl/qcar_profiles.xml needs no rebuild.
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit --exit-code-from plant
# Signals land in ./docker/out/signals.csv (the plant writes them at the end)
# and the recording in ./docker/out/run.mcap: --abort-on-container-exit stops
# the other services with SIGTERM once the plant has finished, and SIGTERM
# makes qcar-recorder close the file with its summary and footer.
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
    networks: {qcar: {ipv4_address: 10.231.0.1}}
    command: ["qcar-road", "--road", "step", "--domain", "42", "--transport", "udp", "--timing", "lockstep"]
  controller:
    <<: *qcar
    networks: {qcar: {ipv4_address: 10.231.0.2}}
    command: ["qcar-controller", "--law", "pa", "--strength", "10", "--domain", "42", "--transport", "udp",
              "--timing", "lockstep"]
  recorder:
    <<: *qcar
    networks: {qcar: {ipv4_address: 10.231.0.3}}
    volumes:
      - ../idl/qcar_profiles.xml:/etc/qcar/qcar_profiles.xml:ro
      - ./out:/out
    command: ["qcar-recorder", "--out", "/out/run.mcap", "--domain", "42", "--transport", "udp",
              "--timing", "lockstep"]
    # Started before the plant: the file exists once qcar-recorder has opened it
    # (its readers follow at once; the lockstep writers are TRANSIENT_LOCAL, so
    # samples sent before discovery completes still reach it).
    healthcheck:
      test: ["CMD-SHELL", "test -s /out/run.mcap"]
      interval: 1s
      timeout: 1s
      retries: 30
    stop_grace_period: 10s
  plant:
    <<: *qcar
    networks: {qcar: {ipv4_address: 10.231.0.4}}
    depends_on:
      road: {condition: service_started}
      controller: {condition: service_started}
      recorder: {condition: service_healthy}
    volumes:
      - ../idl/qcar_profiles.xml:/etc/qcar/qcar_profiles.xml:ro
      - ./out:/out
    command: ["qcar-plant", "--mode", "active", "--domain", "42", "--transport", "udp", "--timing", "lockstep",
              "--duration", "15", "--out", "/out/signals.csv", "--summary", "/out/plant-summary.json"]

# Fixed addresses (the same /24 as `qcar run --hosts netns`, docs/hosts.md), so
# an initial-peers list or a discovery server can name them; compose.server.yaml
# adds the discovery server (`[run] discovery = "server"`).
networks:
  qcar:
    ipam:
      config:
        - subnet: 10.231.0.0/24
