# The shared L2 top-k cache of the llm replicas (GRACE_CACHE_L2=redis://...).
# A cache only: no persistence, LRU eviction at maxmemory; losing it costs
# backend calls, not answers.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-redis
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-redis
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: grace-redis
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
      containers:
        - name: redis
          image: redis:7.0-bookworm
          args:
            - --save
            - ""
            - --appendonly
            - "no"
            - --maxmemory
            - 512mb
            - --maxmemory-policy
            - allkeys-lru
          ports:
            - name: redis
              containerPort: 6379
          readinessProbe:
            tcpSocket:
              port: 6379
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: 6379
            periodSeconds: 20
          resources:
            requests:
              cpu: 100m
              memory: 600Mi
            limits:
              memory: 768Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: grace-redis
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-redis
spec:
  selector:
    app.kubernetes.io/name: grace-redis
  ports:
    - name: redis
      port: 6379
      targetPort: 6379
