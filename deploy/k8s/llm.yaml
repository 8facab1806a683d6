# grace-llm: Score with the top-k cache (L1 in the pod, L2 shared in grace-redis);
# the backend comes from grace-llm-config.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-llm
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-llm
    app.kubernetes.io/component: llm
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-llm
  strategy:
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9102"
      labels:
        app.kubernetes.io/name: grace-llm
        app.kubernetes.io/component: llm
    spec:
      # Longer than GRACE_SHUTDOWN_GRACE_MS + preStop: SIGTERM drains first.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: llm
          image: grace-llm
          envFrom:
            - configMapRef:
                name: grace-llm-config
          env:
            - name: GRACE_API_KEY_FILE
              value: /var/run/secrets/grace/api-key
          ports:
            - name: grpc
              containerPort: 7102
            - name: metrics
              containerPort: 9102
          # The gRPC health protocol: NOT_SERVING until the model is loaded
          # and again while draining, so readiness takes the pod out first.
          startupProbe:
            grpc:
              port: 7102
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 7102
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 7102
            periodSeconds: 20
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            # Lets endpoints and the orchestrator's DNS resolution drop the
            # pod before the server stops accepting calls.
            preStop:
              exec:
                command: ["sleep", "5"]
          # Measured VmRSS (tests/deploy/prometheus_scrape_test.py): 24 MiB idle, 29 MiB after a
          # batch; the in-process L1 cache grows with GRACE_CACHE_L1_ENTRIES, hence the headroom.
          resources:
            requests:
              cpu: 250m
              memory: 128Mi
            limits:
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
            - name: api-key
              mountPath: /var/run/secrets/grace
              readOnly: true
      volumes:
        - name: tmp
          emptyDir: {}
        - name: api-key
          secret:
            secretName: grace-llm-api-key
            optional: true
---
# Headless: DNS returns every ready pod, so dns:/// round_robin clients
# balance per call across replicas (a ClusterIP would pin one connection).
apiVersion: v1
kind: Service
metadata:
  name: grace-llm
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-llm
    app.kubernetes.io/component: llm
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: grace-llm
  ports:
    - name: grpc
      port: 7102
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9102
      targetPort: metrics
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: grace-llm
  labels:
    app.kubernetes.io/part-of: grace
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: grace-llm
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: grace-llm
  labels:
    app.kubernetes.io/part-of: grace
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-llm
