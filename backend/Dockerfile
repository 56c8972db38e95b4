# syntax=docker/dockerfile:1.6
# The kinegraph server image (API and Celery worker). Build from the repository root:
#   docker build -f backend/Dockerfile -t kinegraph .

# ---- browser apps: viewer/ and frontend/ with their npm dependencies (three.js) -----------------
FROM node:20-bookworm-slim AS web
WORKDIR /web
RUN --mount=type=bind,source=.,target=/ctx \
    for d in viewer frontend; do \
      mkdir -p "$d"; \
      if [ -d "/ctx/$d" ]; then \
        (cd "/ctx/$d" && tar --exclude=node_modules -cf - .) | tar -xf - -C "$d"; \
        if [ -f "$d/package-lock.json" ]; then (cd "$d" && npm ci --omit=dev --no-audit --no-fund); fi; \
      fi; \
    done

# ---- Python server ------------------------------------------------------------------------------
FROM python:3.11-slim-bookworm
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    KINEGRAPH_VIEWER_DIR=/app/viewer KINEGRAPH_FRONTEND_DIR=/app/frontend KINEGRAPH_DATA_DIR=/data
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libgomp1 ffmpeg && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY backend/requirements.txt backend/requirements.txt
RUN pip install -r backend/requirements.txt
COPY backend/ backend/
RUN pip install --no-deps ./backend
COPY --from=web /web/viewer /app/viewer
COPY --from=web /web/frontend /app/frontend
RUN useradd --system --uid 10001 --home /data kinegraph && mkdir -p /data && chown kinegraph /data
USER kinegraph
VOLUME /data
EXPOSE 8000
CMD ["kinegraph", "serve", "--host", "0.0.0.0", "--port", "8000", "--data", "/data"]
