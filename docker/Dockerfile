# egoexo-server on Debian bookworm, built with the same install script as the README.
#   docker build -f docker/Dockerfile -t egoexo .
#   docker run --rm -p 8080:8080 egoexo            # then open http://localhost:8080/
FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# Dependencies first, so that code changes do not reinstall them.
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends ca-certificates \
    && scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DEGOEXO_BUILD_TESTS=OFF \
    && cmake --build build -j "$(nproc)"
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q '\"ok\"' <&3"]
ENTRYPOINT ["/src/build/bin/egoexo-server", "--bind", "0.0.0.0", "--port", "8080"]
CMD ["--demo"]
