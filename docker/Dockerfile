# qcar on Debian 12, built by the same setup script as a developer machine:
# build.sh installs the Debian packages it lists (apt), configures and builds.
# One stage on purpose: the image has exactly the packages build.sh installs,
# so it can never drift from the setup script.
#   docker build -f docker/Dockerfile -t qcar .
FROM debian:12
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/qcar
COPY . .
RUN rm -rf build build-* && ./build.sh && rm -rf /var/lib/apt/lists/*
# qcar, qcar-plant, qcar-road, qcar-controller (and qcar-recorder) in build/bin;
# the QoS profiles next to them in build/share/qcar (found as ../share/qcar).
ENV PATH=/opt/qcar/build/bin:$PATH
WORKDIR /work
CMD ["qcar", "--help"]
