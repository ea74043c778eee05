# docker compose -f docker/compose.yaml up --build   then open http://localhost:8080/
services:
  egoexo:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      # Loopback only: the page and the tokens travel in clear over HTTP. To serve other
      # machines, put a TLS proxy in front (docker/Caddyfile, docker/nginx.conf) or give the
      # server --tls-cert/--tls-key, and publish that port instead (docs/SECURITY.md).
      - "127.0.0.1:8080:8080"
    restart: unless-stopped
