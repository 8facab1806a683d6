# Flags of each service as GRACE_* environment variables (every flag has
# one: GRACE_LISTEN for --listen, GRACE_MODEL for --model, ...). The pods read
# them with envFrom; after editing, `kubectl -n grace rollout restart deploy`.
# Listen addresses stay the images' defaults (gRPC 71xx, metrics 91xx).
apiVersion: v1
kind: ConfigMap
metadata:
  name: grace-gate-config
  labels:
    app.kubernetes.io/part-of: grace
data:
  GRACE_LOG_LEVEL: info
  GRACE_SHUTDOWN_GRACE_MS: "10000"
  GRACE_MODEL: /models/gate.model
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: grace-autoencoder-config
  labels:
    app.kubernetes.io/part-of: grace
data:
  GRACE_LOG_LEVEL: info
  GRACE_SHUTDOWN_GRACE_MS: "10000"
  GRACE_MODEL: /models/autoencoder.model
---
# The LLM backend. sim is the twin's simulated LLM (demos, load tests). For a
# real model set GRACE_BACKEND to openai-chat (OpenAI, vLLM, llama.cpp
# server, Ollama) or openai-completions, GRACE_BASE_URL to the server, and
# GRACE_MODEL_ID to its model name; the key comes from the grace-llm-api-key
# Secret (GRACE_API_KEY_FILE is set in llm.yaml).
apiVersion: v1
kind: ConfigMap
metadata:
  name: grace-llm-config
  labels:
    app.kubernetes.io/part-of: grace
data:
  GRACE_LOG_LEVEL: info
  GRACE_SHUTDOWN_GRACE_MS: "10000"
  GRACE_BACKEND: sim
  GRACE_CACHE_L2: redis://grace-redis:6379
---
# Backends as dns:/// names of the headless Services: the orchestrator's
# round_robin channel then sees every pod and follows scaling.
apiVersion: v1
kind: ConfigMap
metadata:
  name: grace-orchestrator-config
  labels:
    app.kubernetes.io/part-of: grace
data:
  GRACE_LOG_LEVEL: info
  GRACE_SHUTDOWN_GRACE_MS: "10000"
  GRACE_GATE: dns:///grace-gate.grace.svc.cluster.local:7101
  GRACE_LLM: dns:///grace-llm.grace.svc.cluster.local:7102
  GRACE_AUTOENCODER: dns:///grace-autoencoder.grace.svc.cluster.local:7103
