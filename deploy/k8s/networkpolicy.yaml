# Who reaches which port (the README's threat model). Pods outside these
# rules get nothing: the backends' gRPC ports take only the orchestrator,
# every metrics port takes only Prometheus (pods labelled
# app.kubernetes.io/name: prometheus, in any namespace), Redis takes only
# grace-llm. The orchestrator's gRPC port is the robots' API and stays open
# to the cluster (put an Ingress or a LoadBalancer in front as needed).
# Kubelet probes come from the node and are not subject to these rules on
# the usual CNIs (Calico, Cilium); a CNI without NetworkPolicy support
# ignores them, so they are a second wall, not the only one (mTLS is).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: grace-default-deny
  labels:
    app.kubernetes.io/part-of: grace
spec:
  podSelector: {}
  policyTypes: ["Ingress"]
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: grace-backends
  labels:
    app.kubernetes.io/part-of: grace
spec:
  podSelector:
    matchExpressions:
      - key: app.kubernetes.io/component
        operator: In
        values: ["gate", "llm", "autoencoder"]
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: grace-orchestrator
      ports:
        - port: grpc
          protocol: TCP
    - from:
        - namespaceSelector: {}
          podSelector:
            matchLabels:
              app.kubernetes.io/name: prometheus
      ports:
        - port: metrics
          protocol: TCP
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: grace-orchestrator
  labels:
    app.kubernetes.io/part-of: grace
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: grace-orchestrator
  policyTypes: ["Ingress"]
  ingress:
    - ports:
        - port: grpc
          protocol: TCP
    - from:
        - namespaceSelector: {}
          podSelector:
            matchLabels:
              app.kubernetes.io/name: prometheus
      ports:
        - port: metrics
          protocol: TCP
---
# Redis has no TLS here (Debian's hiredis 0.14 has none): only grace-llm
# pods reach it, and it asks for a password (see the README's Security section).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: grace-redis
  labels:
    app.kubernetes.io/part-of: grace
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: grace-redis
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/component: llm
      ports:
        - port: 6379
          protocol: TCP
