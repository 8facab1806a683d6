# Mutual TLS on every hop and bearer tokens for clients, on top of compose.yaml:
#   grace certs --out deploy/certs --tokens      (CA, one certificate per service, tokens.txt)
#   chmod 0644 deploy/certs/*.key                (the containers run as uid 10001; or chown 10001 them)
#   docker compose -f deploy/compose.yaml -f deploy/compose.tls.yaml up -d --build
#   grace assess --orchestrator 127.0.0.1:7100 --tls-ca deploy/certs/ca.crt \
#     --tls-client-cert deploy/certs/client.crt --tls-client-key deploy/certs/client.key \
#     --token-file deploy/certs/client.token --features ...
# Each service serves its own certificate (names: the compose service name,
# grace-<service>, localhost, 127.0.0.1), requires client certificates signed
# by the stack's CA and checks tokens.txt; the orchestrator presents its
# certificate (grace-orchestrator, permission internal) to the backends.
# Certificates and tokens.txt are re-read when they change on disk.
# Health checks need no token but, under mTLS, a client certificate.
x-tls-health: &tls-health
  test: ["CMD", "grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
         "--tls-client-cert", "/certs/client.crt", "--tls-client-key", "/certs/client.key"]
  interval: 10s
  timeout: 3s
  start_period: 30s
  retries: 3

services:
  gate:
    environment:
      GRACE_TLS_CERT: /certs/gate.crt
      GRACE_TLS_KEY: /certs/gate.key
      GRACE_TLS_CLIENT_CA: /certs/ca.crt
      GRACE_AUTH_TOKENS: /certs/tokens.txt
    volumes:
      - ${GRACE_CERTS_DIR:-./certs}:/certs:ro
    healthcheck: *tls-health

  autoencoder:
    environment:
      GRACE_TLS_CERT: /certs/autoencoder.crt
      GRACE_TLS_KEY: /certs/autoencoder.key
      GRACE_TLS_CLIENT_CA: /certs/ca.crt
      GRACE_AUTH_TOKENS: /certs/tokens.txt
    volumes:
      - ${GRACE_CERTS_DIR:-./certs}:/certs:ro
    healthcheck: *tls-health

  llm:
    environment:
      GRACE_TLS_CERT: /certs/llm.crt
      GRACE_TLS_KEY: /certs/llm.key
      GRACE_TLS_CLIENT_CA: /certs/ca.crt
      GRACE_AUTH_TOKENS: /certs/tokens.txt
    volumes:
      - ${GRACE_CERTS_DIR:-./certs}:/certs:ro
    healthcheck: *tls-health

  orchestrator:
    environment:
      GRACE_TLS_CERT: /certs/orchestrator.crt
      GRACE_TLS_KEY: /certs/orchestrator.key
      GRACE_TLS_CLIENT_CA: /certs/ca.crt
      GRACE_AUTH_TOKENS: /certs/tokens.txt
      # Towards the backends: verify them with the CA, present grace-orchestrator.
      GRACE_TLS_CA: /certs/ca.crt
      GRACE_TLS_CLIENT_CERT: /certs/orchestrator.crt
      GRACE_TLS_CLIENT_KEY: /certs/orchestrator.key
    volumes:
      - ${GRACE_CERTS_DIR:-./certs}:/certs:ro
    healthcheck: *tls-health
