# The service (API + worker) of the Recupera-Reha control stack.
# Build from the repository root:  docker build -f docker/Dockerfile -t recupera-exo .
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    XDG_CACHE_HOME=/data/cache

# A C compiler: the hybrid model's real-time cycle and the CAN layer's CRC are compiled at
# first use (solver/native/library.py; the Python headers come with this image) into
# $XDG_CACHE_HOME, on the data volume that the unprivileged user owns. Versions
# are not pinned: the base image's tag fixes the Debian release, whose security updates
# replace exact package versions.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*

RUN groupadd --system --gid 10001 exo \
    && useradd --system --uid 10001 --gid exo --home-dir /srv/exo exo

WORKDIR /srv/exo
COPY pyproject.toml README.md ./
COPY server ./server
COPY solver ./solver
COPY hardware ./hardware
COPY console ./console
COPY migrations ./migrations
RUN pip install --no-cache-dir . && mkdir -p /data && chown 10001:10001 /data

USER 10001:10001
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s \
    CMD ["python", "-c", "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=4).status != 200)"]
CMD ["exo", "up", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
