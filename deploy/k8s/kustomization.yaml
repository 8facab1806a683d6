# GRACE on Kubernetes: kubectl apply -k deploy/k8s
# Overlays set image tags (images:), replicas, the LLM backend (configmap.yaml)
# and the API key (secret.yaml); see the README's Deploy section.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: grace
# Every manifest carries app.kubernetes.io/part-of: grace itself instead of a
# `labels:` transformer, which the kustomize inside Debian's kubectl 1.20
# (kubernetes-client) does not know; `commonLabels` would also rewrite the
# immutable Deployment selectors.
resources:
  - namespace.yaml
  - configmap.yaml
  - secret.yaml
  - models-pvc.yaml
  - redis.yaml
  - gate.yaml
  - llm.yaml
  - autoencoder.yaml
  - orchestrator.yaml
  - networkpolicy.yaml
images:
  - name: grace-gate
    newTag: "0.1.0"
  - name: grace-llm
    newTag: "0.1.0"
  - name: grace-autoencoder
    newTag: "0.1.0"
  - name: grace-orchestrator
    newTag: "0.1.0"
