# docker compose -f docker/compose.yaml up --build   then open http://localhost:8080/
services:
  egoexo:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8080:8080"
    restart: unless-stopped
