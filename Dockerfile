# skinfem on Debian 13: the same package list as env/bootstrap (env/packages.txt), then skinfem itself.
#   docker build -t skinfem .
#   docker run --rm -v "$PWD/out:/out" skinfem skinfem run /opt/skinfem/demos/paper.toml --out /out
FROM debian:trixie
COPY env/packages.txt /tmp/packages.txt
RUN apt-get update \
 && grep -v '^\s*#' /tmp/packages.txt | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
COPY . /opt/skinfem
RUN pip install --break-system-packages --no-deps --no-build-isolation /opt/skinfem
ENV OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 \
    XDG_CONFIG_HOME=/opt/skinfem/env/config
WORKDIR /work
CMD ["skinfem", "--help"]
