# One API + worker container on a SQLite volume; the database migrates at start.
# `docker compose -f docker/compose.yaml up`, then open http://localhost:8000/console
services:
  exo:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - exo-data:/data
    restart: unless-stopped
    stop_grace_period: 30s

volumes:
  exo-data:
