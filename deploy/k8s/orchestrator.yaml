# grace-orchestrator: Assess, the robots' API. Calls gate and llm concurrently,
# the autoencoder on uncertain scenes.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-orchestrator
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-orchestrator
    app.kubernetes.io/component: orchestrator
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-orchestrator
  strategy:
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
      labels:
        app.kubernetes.io/name: grace-orchestrator
        app.kubernetes.io/component: orchestrator
    spec:
      # Longer than GRACE_SHUTDOWN_GRACE_MS + preStop: SIGTERM drains first.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: orchestrator
          image: grace-orchestrator
          envFrom:
            - configMapRef:
                name: grace-orchestrator-config
          ports:
            - name: grpc
              containerPort: 7100
            - name: metrics
              containerPort: 9100
          # The gRPC health protocol: NOT_SERVING until the model is loaded
          # and again while draining, so readiness takes the pod out first.
          startupProbe:
            grpc:
              port: 7100
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 7100
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 7100
            periodSeconds: 20
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            # Lets endpoints and the orchestrator's DNS resolution drop the
            # pod before the server stops accepting calls.
            preStop:
              exec:
                command: ["sleep", "5"]
          # Measured VmRSS (tests/deploy/prometheus_scrape_test.py): 19 MiB idle, 20 MiB after a batch.
          resources:
            requests:
              cpu: 250m
              memory: 48Mi
            limits:
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
---
# Headless: DNS returns every ready pod, so dns:/// round_robin clients
# balance per call across replicas (a ClusterIP would pin one connection).
apiVersion: v1
kind: Service
metadata:
  name: grace-orchestrator
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-orchestrator
    app.kubernetes.io/component: orchestrator
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: grace-orchestrator
  ports:
    - name: grpc
      port: 7100
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9100
      targetPort: metrics
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: grace-orchestrator
  labels:
    app.kubernetes.io/part-of: grace
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: grace-orchestrator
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
  name: grace-orchestrator
  labels:
    app.kubernetes.io/part-of: grace
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-orchestrator
