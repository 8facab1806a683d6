# Recording rules and alerts for the four GRACE services. The job labels are
# grace-orchestrator, grace-gate, grace-llm, grace-autoencoder (prometheus.yml,
# prometheus-k8s.yml); the service label comes from the services' own metrics.
# Tested by alerts_test.yml (promtool test rules, run by tests/deploy).
groups:
  - name: grace-recording
    rules:
      # Calls a client made: health checks and reflection excluded, so probe
      # traffic does not dilute error ratios on a quiet service.
      - record: grace:rpc_requests:rate5m
        expr: >
          sum by (service, method, code) (
            rate(grace_rpc_requests_total{method!~"Check|Watch|ServerReflectionInfo"}[5m]))
      # Server-side failures only; a client's bad input (INVALID_ARGUMENT,
      # NOT_FOUND, ...) or cancellation is not the service's error. A service
      # without errors gets 0 (an error series exists only once one happened).
      - record: grace:rpc_error_ratio:rate5m
        expr: >
          (sum by (service) (grace:rpc_requests:rate5m{code=~"UNKNOWN|DEADLINE_EXCEEDED|RESOURCE_EXHAUSTED|FAILED_PRECONDITION|ABORTED|UNIMPLEMENTED|INTERNAL|UNAVAILABLE|DATA_LOSS"})
            or 0 * sum by (service) (grace:rpc_requests:rate5m))
          / sum by (service) (grace:rpc_requests:rate5m)
      # p99 of the per-call methods (batch and stream calls scale with their
      # size and are left out of the latency budget).
      - record: grace:rpc_duration_seconds:p99_5m
        expr: >
          histogram_quantile(0.99, sum by (service, method, le) (
            rate(grace_rpc_duration_seconds_bucket{method!~"Check|Watch|ServerReflectionInfo|.*Batch|.*Stream"}[5m])))
      - record: grace:rpc_duration_seconds:p50_5m
        expr: >
          histogram_quantile(0.5, sum by (service, method, le) (
            rate(grace_rpc_duration_seconds_bucket{method!~"Check|Watch|ServerReflectionInfo|.*Batch|.*Stream"}[5m])))
      # Latency budgets (p99, seconds) per service; edit here to change the
      # GraceLatencyP99OverBudget thresholds. llm and orchestrator include a
      # real LLM backend call on a cache miss.
      - record: grace:rpc_latency_budget_seconds
        expr: vector(0.1)
        labels:
          service: gate
      - record: grace:rpc_latency_budget_seconds
        expr: vector(0.1)
        labels:
          service: autoencoder
      - record: grace:rpc_latency_budget_seconds
        expr: vector(5)
        labels:
          service: llm
      - record: grace:rpc_latency_budget_seconds
        expr: vector(5)
        labels:
          service: orchestrator
      - record: grace:llm_backend_error_ratio:rate5m
        expr: >
          sum by (backend) (rate(grace_llm_backend_requests_total{code!="OK"}[5m]))
          / sum by (backend) (rate(grace_llm_backend_requests_total[5m]))
      # Share of lookups answered, per tier (single_flight coalescing excluded).
      - record: grace:llm_cache_hit_ratio:rate5m
        expr: >
          sum by (tier) (rate(grace_llm_cache_lookups_total{result="hit"}[5m]))
          / sum by (tier) (rate(grace_llm_cache_lookups_total{result=~"hit|miss|error"}[5m]))
      # What the orchestrator sees of its backends (the gate, llm and
      # autoencoder as one client experiences them, retries included).
      - record: grace:orchestrator_backend_error_ratio:rate5m
        expr: >
          (sum by (backend) (rate(grace_orchestrator_backend_requests_total{code=~"UNKNOWN|DEADLINE_EXCEEDED|RESOURCE_EXHAUSTED|FAILED_PRECONDITION|ABORTED|UNIMPLEMENTED|INTERNAL|UNAVAILABLE|DATA_LOSS"}[5m]))
            or 0 * sum by (backend) (rate(grace_orchestrator_backend_requests_total[5m])))
          / sum by (backend) (rate(grace_orchestrator_backend_requests_total[5m]))
      - record: grace:route:rate5m
        expr: sum by (route) (rate(grace_route_total[5m]))

  - name: grace-alerts
    rules:
      - alert: GraceHighErrorRatio
        # At least one call a minute, so a single failure on an idle service
        # does not page.
        expr: >
          grace:rpc_error_ratio:rate5m > 0.05
          and on (service) sum by (service) (grace:rpc_requests:rate5m) > 1/60
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.service }}: {{ $value | humanizePercentage }} of calls fail"
          description: >
            More than 5% of {{ $labels.service }} calls ended with a server-side
            gRPC error for 5 minutes. See grace_rpc_requests_total by code and
            the service's logs.
      - alert: GraceLatencyP99OverBudget
        expr: grace:rpc_duration_seconds:p99_5m > on (service) group_left () grace:rpc_latency_budget_seconds
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.service }}/{{ $labels.method }} p99 is {{ $value | humanizeDuration }}"
          description: >
            The p99 latency of {{ $labels.service }} {{ $labels.method }} has been over
            its budget (grace:rpc_latency_budget_seconds) for 10 minutes. Scale the
            service (its HPA's maxReplicas) or check its backends.
      - alert: GraceLlmBackendFailing
        expr: grace:llm_backend_error_ratio:rate5m > 0.2
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "LLM backend {{ $labels.backend }}: {{ $value | humanizePercentage }} of queries fail"
          description: >
            More than 20% of queries to the LLM backend {{ $labels.backend }} failed
            for 5 minutes (after retries). Cache hits still answer; misses fail.
            Check the backend server, GRACE_BASE_URL and the API key.
      - alert: GraceServiceDown
        expr: up{job=~"grace-(orchestrator|gate|llm|autoencoder)"} == 0
        for: 2m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.job }} target {{ $labels.instance }} is down"
          description: >
            Prometheus could not scrape {{ $labels.job }} at {{ $labels.instance }}
            for 2 minutes: the process is gone or its metrics port is unreachable.
      - alert: GraceServiceMissing
        expr: >
          absent(up{job="grace-orchestrator"}) or absent(up{job="grace-gate"})
          or absent(up{job="grace-llm"}) or absent(up{job="grace-autoencoder"})
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.job }} has no scrape targets"
          description: >
            Prometheus has found no {{ $labels.job }} instance for 5 minutes (no pods
            behind the Service, or the scrape config lost it).
      - alert: GraceOrchestratorBackendErrors
        expr: grace:orchestrator_backend_error_ratio:rate5m > 0.05
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "orchestrator -> {{ $labels.backend }}: {{ $value | humanizePercentage }} of calls fail"
          description: >
            More than 5% of the orchestrator's calls to its {{ $labels.backend }} backend
            failed for 5 minutes (NOT_SERVING replicas, timeouts, no endpoints). Check
            that backend's pods and the orchestrator's GRACE_GATE / GRACE_LLM / GRACE_AUTOENCODER.
      - alert: GraceModelReloadFailed
        expr: increase(grace_model_reload_total{result="error"}[15m]) > 0
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.service }}: a model reload failed ({{ $labels.instance }})"
          description: >
            {{ $labels.service }} could not load its --model artifact on SIGHUP in the
            last 15 minutes and keeps serving the previous model (grace_model_info
            says which). See the service's log for the file and the reason.
