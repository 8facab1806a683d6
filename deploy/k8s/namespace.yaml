apiVersion: v1
kind: Namespace
metadata:
  name: grace
  labels:
    app.kubernetes.io/part-of: grace
