# promtool test rules alerts_test.yml (run by tests/deploy): every alert in
# alerts.yml fires on the failure it names and stays quiet on healthy or
# client-caused traffic.
rule_files:
  - alerts.yml
evaluation_interval: 1m
tests:
  # Orchestrator: 10 calls/s OK, 1/s UNAVAILABLE (9% server errors).
  # Gate: many INVALID_ARGUMENT (client errors) and failing health checks,
  # neither of which is the service's error.
  - interval: 1m
    input_series:
      - series: 'grace_rpc_requests_total{job="grace-orchestrator",service="orchestrator",method="Assess",code="OK"}'
        values: '0+600x30'
      - series: 'grace_rpc_requests_total{job="grace-orchestrator",service="orchestrator",method="Assess",code="UNAVAILABLE"}'
        values: '0+60x30'
      - series: 'grace_rpc_requests_total{job="grace-gate",service="gate",method="Classify",code="OK"}'
        values: '0+600x30'
      - series: 'grace_rpc_requests_total{job="grace-gate",service="gate",method="Classify",code="INVALID_ARGUMENT"}'
        values: '0+600x30'
      - series: 'grace_rpc_requests_total{job="grace-gate",service="gate",method="Check",code="UNAVAILABLE"}'
        values: '0+600x30'
      # An idle llm with one failure: below the minimum traffic.
      - series: 'grace_rpc_requests_total{job="grace-llm",service="llm",method="Score",code="INTERNAL"}'
        values: '0 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 4m
        alertname: GraceHighErrorRatio
        exp_alerts: []
      - eval_time: 15m
        alertname: GraceHighErrorRatio
        exp_alerts:
          - exp_labels:
              severity: critical
              service: orchestrator
            exp_annotations:
              summary: "orchestrator: 9.091% of calls fail"
              description: >
                More than 5% of orchestrator calls ended with a server-side
                gRPC error for 5 minutes. See grace_rpc_requests_total by code and
                the service's logs.
    promql_expr_test:
      - expr: grace:rpc_error_ratio:rate5m{service="gate"}
        eval_time: 15m
        exp_samples:
          - labels: 'grace:rpc_error_ratio:rate5m{service="gate"}'
            value: 0

  # Gate Classify calls take 100..250 ms (p99 ~249 ms, budget 100 ms);
  # orchestrator Assess 0.5..1 s (budget 5 s); a slow AssessBatch is exempt.
  - interval: 1m
    input_series:
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-gate",service="gate",method="Classify",le="0.1"}'
        values: '0x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-gate",service="gate",method="Classify",le="0.25"}'
        values: '0+60x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-gate",service="gate",method="Classify",le="+Inf"}'
        values: '0+60x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-orchestrator",service="orchestrator",method="Assess",le="0.5"}'
        values: '0x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-orchestrator",service="orchestrator",method="Assess",le="1"}'
        values: '0+60x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-orchestrator",service="orchestrator",method="Assess",le="+Inf"}'
        values: '0+60x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-orchestrator",service="orchestrator",method="AssessBatch",le="10"}'
        values: '0x30'
      - series: 'grace_rpc_duration_seconds_bucket{job="grace-orchestrator",service="orchestrator",method="AssessBatch",le="+Inf"}'
        values: '0+60x30'
    alert_rule_test:
      - eval_time: 8m
        alertname: GraceLatencyP99OverBudget
        exp_alerts: []
      - eval_time: 20m
        alertname: GraceLatencyP99OverBudget
        exp_alerts:
          - exp_labels:
              severity: warning
              service: gate
              method: Classify
            exp_annotations:
              summary: "gate/Classify p99 is 248.5ms"
              description: >
                The p99 latency of gate Classify has been over
                its budget (grace:rpc_latency_budget_seconds) for 10 minutes. Scale the
                service (its HPA's maxReplicas) or check its backends.

  # openai-chat fails half its queries; the sim backend is healthy.
  - interval: 1m
    input_series:
      - series: 'grace_llm_backend_requests_total{job="grace-llm",backend="openai-chat",code="OK"}'
        values: '0+60x30'
      - series: 'grace_llm_backend_requests_total{job="grace-llm",backend="openai-chat",code="UNAVAILABLE"}'
        values: '0+60x30'
      - series: 'grace_llm_backend_requests_total{job="grace-llm",backend="sim",code="OK"}'
        values: '0+600x30'
      - series: 'grace_llm_backend_requests_total{job="grace-llm",backend="sim",code="UNAVAILABLE"}'
        values: '0x30'
    alert_rule_test:
      - eval_time: 3m
        alertname: GraceLlmBackendFailing
        exp_alerts: []
      - eval_time: 15m
        alertname: GraceLlmBackendFailing
        exp_alerts:
          - exp_labels:
              severity: critical
              backend: openai-chat
            exp_annotations:
              summary: "LLM backend openai-chat: 50% of queries fail"
              description: >
                More than 20% of queries to the LLM backend openai-chat failed
                for 5 minutes (after retries). Cache hits still answer; misses fail.
                Check the backend server, GRACE_BASE_URL and the API key.

  # The gate's one target stops answering at minute 5; the others stay up.
  - interval: 1m
    input_series:
      - series: 'up{job="grace-gate",instance="gate:9101"}'
        values: '1 1 1 1 1 0 0 0 0 0 0 0'
      - series: 'up{job="grace-orchestrator",instance="orchestrator:9100"}'
        values: '1x12'
      - series: 'up{job="grace-llm",instance="llm:9102"}'
        values: '1x12'
      - series: 'up{job="grace-autoencoder",instance="autoencoder:9103"}'
        values: '1x12'
    alert_rule_test:
      - eval_time: 6m
        alertname: GraceServiceDown
        exp_alerts: []
      - eval_time: 8m
        alertname: GraceServiceDown
        exp_alerts:
          - exp_labels:
              severity: critical
              job: grace-gate
              instance: gate:9101
            exp_annotations:
              summary: "grace-gate target gate:9101 is down"
              description: >
                Prometheus could not scrape grace-gate at gate:9101
                for 2 minutes: the process is gone or its metrics port is unreachable.
      - eval_time: 10m
        alertname: GraceServiceMissing
        exp_alerts: []

  # No llm target at all (e.g. scaled to zero); the other three are scraped.
  - interval: 1m
    input_series:
      - series: 'up{job="grace-gate",instance="gate:9101"}'
        values: '1x12'
      - series: 'up{job="grace-orchestrator",instance="orchestrator:9100"}'
        values: '1x12'
      - series: 'up{job="grace-autoencoder",instance="autoencoder:9103"}'
        values: '1x12'
    alert_rule_test:
      - eval_time: 3m
        alertname: GraceServiceMissing
        exp_alerts: []
      - eval_time: 10m
        alertname: GraceServiceMissing
        exp_alerts:
          - exp_labels:
              severity: critical
              job: grace-llm
            exp_annotations:
              summary: "grace-llm has no scrape targets"
              description: >
                Prometheus has found no grace-llm instance for 5 minutes (no pods
                behind the Service, or the scrape config lost it).

  # The orchestrator's llm calls fail 10% of the time; its gate calls do not.
  - interval: 1m
    input_series:
      - series: 'grace_orchestrator_backend_requests_total{job="grace-orchestrator",backend="llm",code="OK"}'
        values: '0+540x30'
      - series: 'grace_orchestrator_backend_requests_total{job="grace-orchestrator",backend="llm",code="DEADLINE_EXCEEDED"}'
        values: '0+60x30'
      - series: 'grace_orchestrator_backend_requests_total{job="grace-orchestrator",backend="gate",code="OK"}'
        values: '0+600x30'
      - series: 'grace_orchestrator_backend_requests_total{job="grace-orchestrator",backend="gate",code="INVALID_ARGUMENT"}'
        values: '0+600x30'
    alert_rule_test:
      - eval_time: 4m
        alertname: GraceOrchestratorBackendErrors
        exp_alerts: []
      - eval_time: 15m
        alertname: GraceOrchestratorBackendErrors
        exp_alerts:
          - exp_labels:
              severity: warning
              backend: llm
            exp_annotations:
              summary: "orchestrator -> llm: 10% of calls fail"
              description: >
                More than 5% of the orchestrator's calls to its llm backend
                failed for 5 minutes (NOT_SERVING replicas, timeouts, no endpoints). Check
                that backend's pods and the orchestrator's GRACE_GATE / GRACE_LLM / GRACE_AUTOENCODER.

  # A gate replica fails one SIGHUP reload at minute 10; the first load was ok.
  - interval: 1m
    input_series:
      - series: 'grace_model_reload_total{job="grace-gate",instance="10.0.0.7:9101",service="gate",result="ok"}'
        values: '1x40'
      - series: 'grace_model_reload_total{job="grace-gate",instance="10.0.0.7:9101",service="gate",result="error"}'
        values: '0x9 1x30'
    alert_rule_test:
      - eval_time: 8m
        alertname: GraceModelReloadFailed
        exp_alerts: []
      - eval_time: 12m
        alertname: GraceModelReloadFailed
        exp_alerts:
          - exp_labels:
              severity: warning
              job: grace-gate
              instance: 10.0.0.7:9101
              service: gate
              result: error
            exp_annotations:
              summary: "gate: a model reload failed (10.0.0.7:9101)"
              description: >
                gate could not load its --model artifact on SIGHUP in the
                last 15 minutes and keeps serving the previous model (grace_model_info
                says which). See the service's log for the file and the reason.
      - eval_time: 35m
        alertname: GraceModelReloadFailed
        exp_alerts: []
