# GRACE on one host: the four services, Redis as the llm replicas' shared L2
# cache, Prometheus (alerts.yml loaded) and Grafana with the GRACE dashboard.
#   grace data synth ... && grace train gate/autoencoder ...   (artifacts into deploy/models/)
#   docker compose -f deploy/compose.yaml up -d --build
#   grace batch --orchestrator 127.0.0.1:7100 ...      (robots' API on host port 7100, loopback only;
#                                                       GRACE_BIND=0.0.0.0 publishes it on every interface)
# Mutual TLS and tokens on every hop: grace certs --out deploy/certs --tokens, then
#   docker compose -f deploy/compose.yaml -f deploy/compose.tls.yaml up -d --build
# Only the orchestrator's gRPC port is published; the backends, Redis and the
# metrics ports are reachable inside the compose network only.
# Scale a stateless service: docker compose -f deploy/compose.yaml up -d --scale llm=3
# (the orchestrator resolves dns:///llm:7102 to every replica, round_robin).
name: grace

x-service: &service
  restart: unless-stopped
  stop_grace_period: 30s
  read_only: true
  tmpfs:
    - /tmp
  security_opt:
    - no-new-privileges:true
  cap_drop:
    - ALL

services:
  gate:
    <<: *service
    build:
      context: ..
      dockerfile: docker/gate.Dockerfile
    image: grace-gate:${GRACE_IMAGE_TAG:-0.1.0}
    environment:
      # The binaries bind to loopback by default; a container must listen on
      # its network interface to be reached by the orchestrator and Prometheus.
      GRACE_LISTEN: 0.0.0.0:7101
      GRACE_METRICS_LISTEN: 0.0.0.0:9101
      GRACE_MODEL: /models/gate.model
      GRACE_LOG_LEVEL: info
    volumes:
      - ${GRACE_MODELS_DIR:-./models}:/models:ro
    expose:
      - "7101"
      - "9101"

  autoencoder:
    <<: *service
    build:
      context: ..
      dockerfile: docker/autoencoder.Dockerfile
    image: grace-autoencoder:${GRACE_IMAGE_TAG:-0.1.0}
    environment:
      GRACE_LISTEN: 0.0.0.0:7103
      GRACE_METRICS_LISTEN: 0.0.0.0:9103
      GRACE_MODEL: /models/autoencoder.model
      GRACE_LOG_LEVEL: info
    volumes:
      - ${GRACE_MODELS_DIR:-./models}:/models:ro
    expose:
      - "7103"
      - "9103"

  llm:
    <<: *service
    build:
      context: ..
      dockerfile: docker/llm.Dockerfile
    image: grace-llm:${GRACE_IMAGE_TAG:-0.1.0}
    # sim by default; for a real model set GRACE_LLM_BACKEND=openai-chat,
    # GRACE_LLM_BASE_URL (vLLM, llama.cpp server, Ollama, OpenAI) and
    # GRACE_LLM_MODEL_ID in deploy/.env, and GRACE_LLM_API_KEY_FILE to a file with the key.
    environment:
      GRACE_LISTEN: 0.0.0.0:7102
      GRACE_METRICS_LISTEN: 0.0.0.0:9102
      GRACE_BACKEND: ${GRACE_LLM_BACKEND:-sim}
      GRACE_BASE_URL: ${GRACE_LLM_BASE_URL:-}
      GRACE_MODEL_ID: ${GRACE_LLM_MODEL_ID:-}
      GRACE_API_KEY_FILE: /run/secrets/llm_api_key
      GRACE_CACHE_L2: redis://redis:6379
      GRACE_LOG_LEVEL: info
    secrets:
      - llm_api_key
    depends_on:
      redis:
        condition: service_healthy
    expose:
      - "7102"
      - "9102"

  orchestrator:
    <<: *service
    build:
      context: ..
      dockerfile: docker/orchestrator.Dockerfile
    image: grace-orchestrator:${GRACE_IMAGE_TAG:-0.1.0}
    environment:
      GRACE_LISTEN: 0.0.0.0:7100
      GRACE_METRICS_LISTEN: 0.0.0.0:9100
      GRACE_GATE: dns:///gate:7101
      GRACE_LLM: dns:///llm:7102
      GRACE_AUTOENCODER: dns:///autoencoder:7103
      GRACE_LOG_LEVEL: info
    depends_on:
      gate:
        condition: service_healthy
      llm:
        condition: service_healthy
      autoencoder:
        condition: service_healthy
    # Published on the host's loopback only unless GRACE_BIND says otherwise.
    ports:
      - "${GRACE_BIND:-127.0.0.1}:${GRACE_PORT:-7100}:7100"
    expose:
      - "9100"

  redis:
    image: redis:7.0-bookworm
    restart: unless-stopped
    command: ["redis-server", "--save", "", "--appendonly", "no", "--maxmemory", "512mb",
              "--maxmemory-policy", "allkeys-lru"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 5
    expose:
      - "6379"

  prometheus:
    image: prom/prometheus:v2.42.0
    restart: unless-stopped
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=15d
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - ./prometheus/alerts.yml:/etc/prometheus/alerts.yml:ro
      - prometheus-data:/prometheus
    ports:
      - "127.0.0.1:${PROMETHEUS_PORT:-9090}:9090"

  grafana:
    image: grafana/grafana:10.2.3
    restart: unless-stopped
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: Viewer
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
    depends_on:
      - prometheus
    ports:
      - "127.0.0.1:${GRAFANA_PORT:-3000}:3000"

secrets:
  llm_api_key:
    # A file holding only the key; the default (empty) suits sim and servers without one.
    file: ${GRACE_LLM_API_KEY_FILE:-/dev/null}

volumes:
  prometheus-data:
