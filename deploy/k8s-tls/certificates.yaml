# cert-manager (https://cert-manager.io) resources for deploy/k8s-tls: a
# private CA issuer and one Certificate per service, written to the Secrets
# the TLS overlay mounts (tls.crt, tls.key, ca.crt). Apply once cert-manager
# runs:  kubectl apply -f deploy/k8s-tls/certificates.yaml
# Not listed in kustomization.yaml: without cert-manager's CRDs it would not apply.
# Use your organisation's issuer in place of the self-signed CA where there is one.
apiVersion: cert-manager.io/v1
kind: Issuer
metadata:
  name: grace-selfsigned
  namespace: grace
spec:
  selfSigned: {}
---
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: grace-ca
  namespace: grace
spec:
  isCA: true
  commonName: GRACE stack CA
  secretName: grace-ca
  privateKey:
    algorithm: ECDSA
    size: 256
  issuerRef:
    name: grace-selfsigned
    kind: Issuer
---
apiVersion: cert-manager.io/v1
kind: Issuer
metadata:
  name: grace-ca
  namespace: grace
spec:
  ca:
    secretName: grace-ca
---
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: grace-gate-tls
  namespace: grace
spec:
  secretName: grace-gate-tls
  duration: 2160h
  renewBefore: 360h
  privateKey:
    algorithm: ECDSA
    size: 256
  usages: ["server auth"]
  dnsNames:
    - grace-gate
    - grace-gate.grace.svc
    - grace-gate.grace.svc.cluster.local
  ipAddresses:
    - 127.0.0.1
  issuerRef:
    name: grace-ca
    kind: Issuer
---
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: grace-llm-tls
  namespace: grace
spec:
  secretName: grace-llm-tls
  duration: 2160h
  renewBefore: 360h
  privateKey:
    algorithm: ECDSA
    size: 256
  usages: ["server auth"]
  dnsNames:
    - grace-llm
    - grace-llm.grace.svc
    - grace-llm.grace.svc.cluster.local
  ipAddresses:
    - 127.0.0.1
  issuerRef:
    name: grace-ca
    kind: Issuer
---
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: grace-autoencoder-tls
  namespace: grace
spec:
  secretName: grace-autoencoder-tls
  duration: 2160h
  renewBefore: 360h
  privateKey:
    algorithm: ECDSA
    size: 256
  usages: ["server auth"]
  dnsNames:
    - grace-autoencoder
    - grace-autoencoder.grace.svc
    - grace-autoencoder.grace.svc.cluster.local
  ipAddresses:
    - 127.0.0.1
  issuerRef:
    name: grace-ca
    kind: Issuer
---
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: grace-orchestrator-tls
  namespace: grace
spec:
  # The orchestrator's certificate is also its client identity towards the
  # backends: grace-orchestrator, the name their tokens.txt grants `internal`.
  secretName: grace-orchestrator-tls
  duration: 2160h
  renewBefore: 360h
  privateKey:
    algorithm: ECDSA
    size: 256
  usages: ["server auth", "client auth"]
  dnsNames:
    - grace-orchestrator
    - grace-orchestrator.grace.svc
    - grace-orchestrator.grace.svc.cluster.local
  ipAddresses:
    - 127.0.0.1
  issuerRef:
    name: grace-ca
    kind: Issuer
---
# The probes' client certificate: it opens the TLS handshake, and no token
# table lists its name, so it reaches health checks only.
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: grace-probe-client-tls
  namespace: grace
spec:
  secretName: grace-probe-client-tls
  commonName: grace-probe
  dnsNames:
    - grace-probe
  privateKey:
    algorithm: ECDSA
    size: 256
  usages: ["client auth"]
  issuerRef:
    name: grace-ca
    kind: Issuer
