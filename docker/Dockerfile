# The same two-command set-up as the README, on a Python 3.11 base image.
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends make gcc g++ git \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /furuta
COPY . .
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
RUN make setup
CMD ["make", "demo"]
