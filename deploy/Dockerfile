# syntax=docker/dockerfile:1
# The service in a container: a build stage with the compilers and -dev packages of
# deploy/debian-packages.txt, and a slim runtime stage with only deploy/runtime-packages.txt,
# the binary, the browser client and its one npm module, running as an unprivileged user.
#   docker build -f deploy/Dockerfile -t frameless .
#   docker run --rm -p 127.0.0.1:8080:8080 -e FRAMELESS_TOKEN=$(openssl rand -hex 16) frameless
# The image serves on 0.0.0.0 inside the container, so it needs FRAMELESS_TOKEN (or an explicit
# --insecure-no-token, for a private network behind a proxy that authenticates).

FROM debian:12 AS build
COPY deploy/debian-packages.txt /tmp/
# Build tools and -dev packages only (the list also holds the test machinery), pinned.
RUN apt-get update \
 && sed 's/#.*//' /tmp/debian-packages.txt | grep -E '^(cmake|ninja-build|g\+\+|pkg-config|openimageio-tools|lib[^=]*-dev)=' \
      | grep -v '^libclang' | xargs apt-get install -y --no-install-recommends \
 && apt-get install -y --no-install-recommends nodejs npm \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY package.json package-lock.json ./
RUN npm ci --omit=dev --no-audit --no-fund
COPY CMakeLists.txt ./
COPY server server
COPY scenes scenes
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build build --target frameless

FROM debian:12-slim
COPY deploy/runtime-packages.txt /tmp/
RUN apt-get update \
 && sed 's/#.*//' /tmp/runtime-packages.txt | grep '=' | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin frameless
COPY --from=build /src/build/bin/frameless /usr/local/bin/frameless
COPY --from=build /src/build/bin/libframeless_image_codec.so /usr/local/lib/frameless/libframeless_image_codec.so
COPY client/web /usr/local/share/frameless/web
COPY --from=build /src/node_modules/fzstd /usr/local/share/frameless/vendor/fzstd
COPY scenes /usr/local/share/frameless/scenes
USER 10001:10001
EXPOSE 8080
# bash's /dev/tcp: the slim image has no curl, and the check needs nothing else.
HEALTHCHECK --interval=10s --timeout=3s --retries=3 --start-period=120s \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q '200 OK' <&3"]
ENTRYPOINT ["/usr/local/bin/frameless", "serve", "--bind", "0.0.0.0", "--port", "8080", \
            "--web-root", "/usr/local/share/frameless/web", "--vendor-root", "/usr/local/share/frameless/vendor"]
