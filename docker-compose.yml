# kinegraph scale-out deployment: API + Celery workers + PostgreSQL + Redis + MinIO (S3-compatible object
# storage). No disk is shared: every blob is an object in the bucket, each container keeps only its own scratch.
#
#   POSTGRES_PASSWORD=... MINIO_ROOT_PASSWORD=... KINEGRAPH_PUBLIC_BASE_URL=http://<this machine>:8000 \
#     docker compose up -d --build
#   docker compose logs api | grep -A1 "admin token"      # the admin token, printed once at first start
#   docker compose up -d --scale worker=3                  # more build workers
#
# Every setting is named in backend/docs/deployment.md. The embedded default (`kinegraph serve`) needs
# none of this; the same code runs here with settings only.

x-kinegraph: &kinegraph
  build:
    context: .
    dockerfile: backend/Dockerfile
  image: kinegraph:latest
  restart: unless-stopped
  environment: &env
    KINEGRAPH_ENV: production
    KINEGRAPH_DATABASE_URL: postgresql+psycopg://kinegraph:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/kinegraph
    KINEGRAPH_REDIS_URL: redis://redis:6379/0
    KINEGRAPH_JOB_RUNNER: celery
    KINEGRAPH_DATA_DIR: /data  # scratch only (uploads in flight, job downloads): the container's own
    KINEGRAPH_BLOB_URL: s3://${KINEGRAPH_BUCKET:-kinegraph}/blobs
    KINEGRAPH_S3_ENDPOINT_URL: http://minio:9000
    # presigned redirects would send tablets to http://minio:9000; turn them on only with a public bucket URL
    KINEGRAPH_BLOB_PRESIGNED_REDIRECTS: "false"
    AWS_ACCESS_KEY_ID: ${MINIO_ROOT_USER:-kinegraph}
    AWS_SECRET_ACCESS_KEY: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD (at least 8 characters)}
    AWS_DEFAULT_REGION: us-east-1
    KINEGRAPH_PUBLIC_BASE_URL: ${KINEGRAPH_PUBLIC_BASE_URL:?set KINEGRAPH_PUBLIC_BASE_URL to the URL tablets use, e.g. http://192.168.1.20:8000}
    KINEGRAPH_ADMIN_TOKEN: ${KINEGRAPH_ADMIN_TOKEN:-}
    KINEGRAPH_CORS_ORIGINS: ${KINEGRAPH_CORS_ORIGINS:-[]}
    KINEGRAPH_METRICS_TOKEN: ${KINEGRAPH_METRICS_TOKEN:-}  # unset: /metrics is off
    KINEGRAPH_LOG_FORMAT: json

services:
  api:
    <<: *kinegraph
    command: ["kinegraph", "serve", "--host", "0.0.0.0", "--port", "8000", "--data", "/data"]
    ports:
      - "${KINEGRAPH_PORT:-8000}:8000"
    depends_on:
      postgres: {condition: service_healthy}
      redis: {condition: service_healthy}
      minio-bucket: {condition: service_completed_successfully}
    # ready: database, queue, bucket and at least one worker seen within KINEGRAPH_WORKER_SEEN_SECONDS
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=5).status != 200)"]
      interval: 10s
      timeout: 8s
      retries: 6
      start_period: 60s

  worker:
    <<: *kinegraph
    command: ["kinegraph", "worker", "--concurrency", "2"]
    depends_on:
      api: {condition: service_started}  # the API runs the migrations; a worker retries until they are there
      minio-bucket: {condition: service_completed_successfully}
    healthcheck:
      test: ["CMD-SHELL", "celery -A kinegraph.jobs.celery_app:celery inspect ping -d celery@$$HOSTNAME --timeout 5 >/dev/null"]
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 30s

  postgres:
    image: postgres:16-bookworm
    restart: unless-stopped
    environment:
      POSTGRES_USER: kinegraph
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
      POSTGRES_DB: kinegraph
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U kinegraph -d kinegraph"]
      interval: 5s
      timeout: 5s
      retries: 12

  redis:
    image: redis:7-bookworm
    restart: unless-stopped
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 12

  minio:
    image: minio/minio:RELEASE.2024-12-18T13-15-44Z
    restart: unless-stopped
    command: ["server", "/data", "--console-address", ":9001"]
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-kinegraph}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD (at least 8 characters)}
    volumes:
      - miniodata:/data
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
      interval: 5s
      timeout: 5s
      retries: 12

  # creates the bucket once (idempotent), then exits
  minio-bucket:
    image: minio/mc:RELEASE.2024-11-21T17-21-54Z
    depends_on:
      minio: {condition: service_healthy}
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-kinegraph}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD (at least 8 characters)}
      BUCKET: ${KINEGRAPH_BUCKET:-kinegraph}
    entrypoint: ["/bin/sh", "-c", "mc alias set local http://minio:9000 \"$$MINIO_ROOT_USER\" \"$$MINIO_ROOT_PASSWORD\" >/dev/null && mc mb --ignore-existing \"local/$$BUCKET\""]

volumes:
  pgdata:
  redisdata:
  miniodata:
