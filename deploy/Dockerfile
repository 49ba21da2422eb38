# The Umwelt image: umwelt-server, umwelt (sessions, watch, sweep, merge,
# reproduce), umwelt-el and umwelt-rl, on Debian 12.
#
#   docker build -f deploy/Dockerfile -t umwelt .
#   docker run --rm -p 127.0.0.1:50051:50051 umwelt          # plaintext, see below
#
# Both stages install their Debian packages with deploy/install-deps.sh,
# the installer the README and CI use: everything to build in the first,
# only the shared libraries (--runtime) in the second.
#
# It builds with Docker's own builder (no `# syntax=` line: that would make
# BuildKit fetch a frontend image from a registry first). deploy/container-test.sh
# builds, runs and checks it; docs/operations.md, "Containers", has the
# rest: a machine that cannot pull debian:bookworm, and a network that
# inspects TLS.
#
# Behind a TLS-inspecting proxy, put the proxy's CA certificate(s), PEM,
# into deploy/extra-ca/*.crt before building: the build stage trusts them
# for `npm ci` (NODE_EXTRA_CA_CERTS). They stay in the build stage; the
# runtime image never contains them.
#
# Build arguments (all optional):
#   CCACHE_REMOTE_STORAGE  a ccache remote storage (http://HOST:PORT/…)
#                          the build stage's compiler caches to, so that a
#                          rebuild after a source change recompiles only what
#                          changed (deploy/container-test.sh serves one)

FROM debian:bookworm AS build
WORKDIR /src
# The installer and the lock files it installs from, first, so that the
# dependency layer is rebuilt only when they change.
COPY deploy/install-deps.sh deploy/install-deps.sh
COPY deploy/tools/package.json deploy/tools/package-lock.json deploy/tools/
COPY agents/node/package.json agents/node/package-lock.json agents/node/
COPY tools/web/package.json tools/web/package-lock.json tools/web/
# Extra CA certificates for the build only (see above); the folder holds
# just a README unless you add some.
COPY deploy/extra-ca/ /tmp/extra-ca/
RUN if ls /tmp/extra-ca/*.crt >/dev/null 2>&1; then \
      cat /tmp/extra-ca/*.crt > /tmp/extra-ca.pem && export NODE_EXTRA_CA_CERTS=/tmp/extra-ca.pem; \
    fi \
 && deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
# Only what the four programs are built from, so that a change to the
# tests, the docs or deploy/ reuses the build layer below.
COPY CMakeLists.txt CMakePresets.json ./
COPY cmake/ cmake/
COPY proto/ proto/
COPY world/ world/
COPY wire/ wire/
COPY server/ server/
COPY client/ client/
COPY agents/ agents/
COPY experiments/ experiments/
COPY tools/ tools/
ARG CCACHE_REMOTE_STORAGE=
RUN export CCACHE_BASEDIR=/src CCACHE_NOHASHDIR=true CCACHE_DIR=/tmp/ccache \
      CCACHE_REMOTE_STORAGE="$CCACHE_REMOTE_STORAGE" CCACHE_REMOTE_ONLY=true \
 && cmake --preset release -DUMWELT_BUILD_TESTS=OFF -DUMWELT_BUILD_BENCH=OFF \
 && cmake --build --preset release --target umwelt-server umwelt umwelt-el umwelt-rl \
 && install -d /out/bin \
 && install -m 0755 build/bin/umwelt-server build/bin/umwelt \
      build/bin/umwelt-el build/bin/umwelt-rl /out/bin/ \
 && strip /out/bin/* \
 && (ccache --show-stats 2>/dev/null | grep -iE 'hits|misses' || true) \
 && rm -rf build /tmp/ccache

FROM debian:bookworm-slim AS runtime
COPY deploy/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
# A user of its own; recordings and sweep results go under /var/lib/umwelt.
RUN groupadd --system --gid 10001 umwelt \
 && useradd --system --uid 10001 --gid umwelt --home-dir /var/lib/umwelt --shell /usr/sbin/nologin umwelt \
 && install -d -o umwelt -g umwelt /var/lib/umwelt /var/lib/umwelt/recordings /var/lib/umwelt/sweeps \
      /run/umwelt
COPY --from=build /out/bin/ /usr/local/bin/
# The example sweep specs (umwelt sweep /usr/local/share/umwelt/sweeps/…).
COPY deploy/sweeps/ /usr/local/share/umwelt/sweeps/
USER 10001:10001
WORKDIR /var/lib/umwelt
EXPOSE 50051
# Healthy while the server's health service says SERVING (NOT_SERVING
# from the first moment of a drain). A server started with TLS needs the
# same --tls-* flags here; see docs/operations.md.
HEALTHCHECK --interval=10s --timeout=5s --start-period=5s --retries=3 \
  CMD ["umwelt", "--server", "127.0.0.1:50051", "--timeout", "3", "health"]
# Plaintext on every address is refused without --insecure-listen: the
# default command is for a private container network. For anything else
# give --tls-cert/--tls-key (mounted files) and an --admin-token-file.
ENTRYPOINT ["umwelt-server"]
CMD ["--listen", "0.0.0.0:50051", "--insecure-listen", "--record-dir", "/var/lib/umwelt/recordings", "--drain-timeout", "20"]
