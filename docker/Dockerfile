# The README's commands on a Python 3.11 base image: `make demo` (default) or `make test`.
#   docker build -f docker/Dockerfile -t furuta . && docker run --rm furuta [make test]
# Real-time runs (furuta run --realtime) schedule the loop at SCHED_FIFO, which a container may
# do only with `docker run --cap-add SYS_NICE` (or `--ulimit rtprio=98`); without it the nodes
# say so and run at normal priority.
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends make gcc g++ \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /furuta
COPY . .
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
CMD ["make", "demo"]
