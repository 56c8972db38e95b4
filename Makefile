# kinegraph — the two commands are `make run` and `make test` (see README.md).
# Every install step the project needs is here, so both work on a fresh Debian 12 machine.

SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
PIP   := $(VENV)/bin/pip
# The capture agent's own environment: MediaPipe 0.10.21 pins numpy<2, the server's pins need numpy 2.
AGENT_VENV := capture-agent/.venv
AGENT_PY   := $(AGENT_VENV)/bin/python
DATA  ?= data
APT_PACKAGES := libusb-1.0-0 libopenni2-dev chromium blender python3-numpy ffmpeg fonts-noto-cjk libfreenect0.5 libgl1 libglib2.0-0

.PHONY: run test setup system python agent node services clean

run: setup
	$(VENV)/bin/kinegraph serve --demo --host 0.0.0.0 --data $(DATA)

test: setup services
	$(PY) -m pytest -q tests
	@if [ -f tests/web/package.json ]; then cd tests/web && npm test --silent; fi

setup: system python agent node

# Debian packages: libusb for open3d-cpu, OpenNI2 and libfreenect (Kinect v1, with fakenect) for the capture agent,
# libGL and GLib for the OpenCV that MediaPipe brings into the agent's environment, Chromium for
# browser tests, Blender + python3-numpy (its glTF add-on) and ffmpeg for the export tests, Noto CJK so Japanese renders.
system:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

python: $(VENV)/.installed

$(VENV)/.installed: backend/pyproject.toml backend/requirements.txt backend/requirements-dev.txt capture-agent/pyproject.toml capture-agent/requirements.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -r backend/requirements-dev.txt -r capture-agent/requirements.txt
	$(PIP) install -q -e backend -e capture-agent
	touch $@

# The agent's environment (kiosk mode, record and the MediaPipe tests run in it): its requirements with
# MediaPipe, and the test photographs (a package installed without its dependencies, never imported).
agent: $(AGENT_VENV)/.installed

$(AGENT_VENV)/.installed: capture-agent/pyproject.toml capture-agent/requirements.txt capture-agent/requirements-mediapipe.txt capture-agent/requirements-photos.txt
	test -x $(AGENT_PY) || python3 -m venv $(AGENT_VENV)
	$(AGENT_VENV)/bin/pip install -q --upgrade pip
	$(AGENT_VENV)/bin/pip install -q -r capture-agent/requirements.txt -r capture-agent/requirements-mediapipe.txt
	$(AGENT_VENV)/bin/pip install -q --no-deps -r capture-agent/requirements-photos.txt
	$(AGENT_VENV)/bin/pip install -q --no-deps -e capture-agent
	$(AGENT_PY) -c "from kinegraph_capture.trackers import mediapipe_available as m; assert m(), 'MediaPipe Pose does not import'"
	touch $@

node:
	@for d in viewer frontend tests/web; do \
	  if [ -f $$d/package.json ]; then \
	    ( cd $$d && { [ -d node_modules ] && [ node_modules -nt package-lock.json ] || npm ci --silent --no-audit --no-fund; } ) || exit 1; \
	  fi; \
	done

# PostgreSQL and Redis are started before each session on this kind of machine; start them if down.
services:
	@pg_isready -q -h 127.0.0.1 -p 5432 2>/dev/null || { \
	  command -v pg_ctlcluster >/dev/null && pg_ctlcluster --skip-systemctl-redirect $$(ls /etc/postgresql) main start || true; }
	@redis-cli -h 127.0.0.1 -p 6379 ping >/dev/null 2>&1 || { \
	  command -v redis-server >/dev/null && redis-server --daemonize yes --bind 127.0.0.1 -::1 --port 6379 \
	    --save "" --appendonly no --dir /var/lib/redis --logfile /var/log/redis/ci.log || true; }

clean:
	rm -rf $(VENV) $(AGENT_VENV) $(DATA) viewer/node_modules frontend/node_modules tests/web/node_modules
