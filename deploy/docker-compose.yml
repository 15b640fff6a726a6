# The server and a load-test client beside it.
#
#   docker compose -f deploy/docker-compose.yml up --build
#
# The loadtest service waits for the server's HEALTHCHECK (motionstyle-client health) to
# pass, registers the style clip mounted from ./data, then runs 64 real-time streams for
# 60 s and writes its JSON report to ./out/loadtest.json. Point MOTIONSTYLE_DATA at a folder
# with a walk.bvh (source) and a style.bvh on the model's skeleton.
name: motionstyle

services:
  server:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: motionstyle:latest
    ports:
      - "50051:50051"   # gRPC
      - "9090:9090"     # Prometheus /metrics
    environment:
      MOTIONSTYLE_MAX_STREAMS: "128"
      MOTIONSTYLE_CACHE_BYTES: "268435456"
      MOTIONSTYLE_LOG_FORMAT: "json"
    volumes:
      - styles:/var/lib/motionstyle
    healthcheck:
      test: ["CMD", "motionstyle-client", "--server", "localhost:50051", "health"]
      interval: 5s
      timeout: 6s
      retries: 12
      start_period: 10s
    stop_grace_period: 30s
    restart: unless-stopped

  loadtest:
    image: motionstyle:latest
    depends_on:
      server:
        condition: service_healthy
    entrypoint: ["motionstyle-client"]
    command:
      - --server=server:50051
      - loadtest
      - --streams=64
      - --duration=60
      - --realtime
      - --styles=/data/style.bvh
      - --in=/data/walk.bvh
      - --json=/out/loadtest.json
    volumes:
      - ${MOTIONSTYLE_DATA:-./data}:/data:ro
      - ./out:/out
    # The image's user is uid 10001; ./out must be writable by it (mkdir -m 777 out).
    healthcheck:
      disable: true
    restart: "no"

volumes:
  styles:
