# dhlab: the REST service and web page in one container.
#
#   docker build -t dhlab .
#   docker run --rm -p 8000:8000 -v dhlab-cache:/var/cache/dhlab dhlab
#
# Settings are the DHLAB_* environment variables (docs/api.md, docs/rooms.md), e.g.
#   docker run -e DHLAB_WORKERS=4 -e DHLAB_WARM=0 ...
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /opt/dhlab

# Dependencies first, read from pyproject.toml, so a code change does not reinstall them.
# (Every dependency has wheels for CPython 3.11 on amd64 and arm64: no compiler is needed.)
COPY pyproject.toml README.md constraints.txt ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" \
        > /tmp/requirements.txt \
    && pip install --no-cache-dir -c constraints.txt -r /tmp/requirements.txt \
    && rm /tmp/requirements.txt

# The code, installed editable as the README does: app/ stays in /opt/dhlab, so the built-in
# robots (/opt/dhlab/robots) and the page (/opt/dhlab/static) are found beside it.
# Owned by root and compiled now: the service user can read the code, not change it.
COPY . .
RUN pip install --no-cache-dir --no-deps -e . \
    && python -m compileall -q app \
    && dhlab robots > /dev/null

# A system user without a login shell; the derivation cache (SQLite + JSON) is its only writable place.
RUN groupadd --system --gid 10001 dhlab \
    && useradd --system --uid 10001 --gid dhlab --create-home --home-dir /home/dhlab --shell /usr/sbin/nologin dhlab \
    && mkdir -p /var/cache/dhlab \
    && chown dhlab:dhlab /var/cache/dhlab

ENV DHLAB_ROBOTS_DIR=/opt/dhlab/robots \
    DHLAB_CACHE_DIR=/var/cache/dhlab
VOLUME ["/var/cache/dhlab"]

USER 10001:10001
EXPOSE 8000

HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status == 200 else 1)"]

# exec form: dhlab (uvicorn) is PID 1 and gets SIGTERM itself, and stops its worker processes.
CMD ["dhlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
