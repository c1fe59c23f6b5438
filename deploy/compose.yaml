# Two dhlab replicas sharing classroom rooms through Redis, behind nginx (websockets passed through).
#   docker compose -f deploy/compose.yaml up --build      → http://localhost:8080
services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--appendonly", "yes"]   # rooms survive a Redis restart too
    volumes: ["redis-data:/data"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s

  dhlab-1: &dhlab
    build: ..
    environment:
      DHLAB_REDIS_URL: redis://redis:6379/0   # rooms shared by every replica with the same URL and prefix
      DHLAB_REDIS_PREFIX: "dhlab:"
      DHLAB_WARM: "1"                          # one replica warms the derivation cache
      DHLAB_WORKERS: "2"
      # replicas on several hosts: the derivation cache in Redis instead of the shared volume (docs/deploy.md)
      # DHLAB_CACHE_REDIS_URL: redis://redis:6379/0
    volumes: ["dhlab-cache:/var/cache/dhlab"]  # one content-addressed derivation cache for both (SQLite)
    depends_on:
      redis: {condition: service_healthy}

  dhlab-2:
    <<: *dhlab
    environment:
      DHLAB_REDIS_URL: redis://redis:6379/0
      DHLAB_REDIS_PREFIX: "dhlab:"
      DHLAB_WARM: "0"
      DHLAB_WORKERS: "2"
      # DHLAB_CACHE_REDIS_URL: redis://redis:6379/0

  proxy:
    image: nginx:1.27-alpine
    ports: ["8080:80"]
    volumes: ["./nginx.conf:/etc/nginx/conf.d/default.conf:ro"]
    depends_on: [dhlab-1, dhlab-2]

volumes:
  redis-data:
  dhlab-cache:
