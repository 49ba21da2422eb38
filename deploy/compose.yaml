# Umwelt on one machine with Docker Compose: the server (recordings on a
# named volume), one EL and one RL agent sharing a lockstep session, and a
# watcher printing one line per tick.
#
#   docker compose -p umwelt -f deploy/compose.yaml up --build
#   docker compose -p umwelt -f deploy/compose.yaml logs -f watcher
#
# (Debian 12's docker-compose 1.29 reads it too; it knows no top-level
# `name:`, hence -p.) UMWELT_PORT sets the published port (default 50051),
# UMWELT_IMAGE the image (default umwelt:latest; `up --no-build` runs one
# built before).
#
# The services talk over the project's private network, in plaintext
# (--insecure-listen); the server's port is published on 127.0.0.1 only.
# For other machines use TLS and an admin token (docs/operations.md).
x-umwelt: &umwelt
  image: ${UMWELT_IMAGE:-umwelt:latest}
  build:
    context: ..
    dockerfile: deploy/Dockerfile

services:
  server:
    <<: *umwelt
    command:
      - --listen=0.0.0.0:50051
      - --insecure-listen
      - --record-dir=/var/lib/umwelt/recordings
      - --drain-timeout=20
    ports:
      - "127.0.0.1:${UMWELT_PORT:-50051}:50051"
    volumes:
      - recordings:/var/lib/umwelt/recordings
    stop_grace_period: 30s
    healthcheck:
      test: ["CMD", "umwelt", "--server", "127.0.0.1:50051", "--timeout", "3", "health"]
      interval: 5s
      timeout: 5s
      retries: 5
      start_period: 5s

  # Creates the shared session (two agents, the paper's maze) and leaves
  # its id in the shared volume for the others.
  session:
    <<: *umwelt
    entrypoint: ["/bin/sh", "-c"]
    command:
      - >-
        umwelt --server server:50051 session create --agents 2 --ticks 2000
        --name "compose: EL and RL" > /tmp/created
        && head -n 1 /tmp/created > /run/umwelt/session
        && cat /tmp/created
    volumes:
      - shared:/run/umwelt
    depends_on:
      server:
        condition: service_healthy

  el:
    <<: *umwelt
    entrypoint: ["/bin/sh", "-c"]
    command:
      - exec umwelt-el --server server:50051 --session "$$(cat /run/umwelt/session)" --seed 1 --name "compose EL"
    volumes:
      - shared:/run/umwelt:ro
    depends_on:
      session:
        condition: service_completed_successfully

  rl:
    <<: *umwelt
    entrypoint: ["/bin/sh", "-c"]
    command:
      - >-
        exec umwelt-rl --server server:50051 --session "$$(cat /run/umwelt/session)"
        --seed 2 --scope 10 --name "compose RL"
    volumes:
      - shared:/run/umwelt:ro
    depends_on:
      session:
        condition: service_completed_successfully

  watcher:
    <<: *umwelt
    entrypoint: ["/bin/sh", "-c"]
    command:
      - exec umwelt --server server:50051 watch --lines "$$(cat /run/umwelt/session)"
    volumes:
      - shared:/run/umwelt:ro
    depends_on:
      session:
        condition: service_completed_successfully

volumes:
  recordings:
  shared:
