# Stand-in for redis:7.0-bookworm (no registry is reachable on the development
# and CI machines): Debian bookworm's redis-server, the same 7.0 series, run
# like the official image (user redis, /data, `command:` from compose).
FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends redis-server \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /data && chown redis:redis /data
USER redis
WORKDIR /data
EXPOSE 6379
CMD ["redis-server"]
