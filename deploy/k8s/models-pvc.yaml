# Model artifacts (gate.model from `grace train gate`, autoencoder.model from
# `grace train autoencoder`), mounted read-only at /models by the gate and autoencoder
# pods. ReadOnlyMany lets every replica on every node mount it; copy the
# artifacts in once (README, Deploy), then `kubectl rollout restart` or send
# SIGHUP to reload without dropping calls.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: grace-models
  labels:
    app.kubernetes.io/part-of: grace
spec:
  accessModes:
    - ReadOnlyMany
  resources:
    requests:
      storage: 1Gi
