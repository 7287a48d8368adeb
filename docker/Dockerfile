# Image that runs the closed-loop demo by default, set up by the same script as `make test`:
#   docker build -f docker/Dockerfile -t mm-smc .
#   docker run --rm -v "$PWD/runs:/ws/runs" mm-smc            # make demo
#   docker run --rm mm-smc make test
FROM python:3.11-slim-bookworm

RUN apt-get update \
 && apt-get install -y --no-install-recommends build-essential cmake make git \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
# Dependencies first (cached layer): the pins and the setup script.
COPY requirements/ requirements/
COPY scripts/ scripts/
COPY src/ src/
RUN PYTHON=python3.11 bash scripts/setup.sh
COPY . .
RUN PYTHON=python3.11 bash scripts/setup.sh

ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
CMD ["make", "demo"]
