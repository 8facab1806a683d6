# grace-autoencoder: Correct and Explain, from the autoencoder artifact on the
# grace-models volume.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-autoencoder
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-autoencoder
    app.kubernetes.io/component: autoencoder
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-autoencoder
  strategy:
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9103"
      labels:
        app.kubernetes.io/name: grace-autoencoder
        app.kubernetes.io/component: autoencoder
    spec:
      # Longer than GRACE_SHUTDOWN_GRACE_MS + preStop: SIGTERM drains first.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: autoencoder
          image: grace-autoencoder
          envFrom:
            - configMapRef:
                name: grace-autoencoder-config
          ports:
            - name: grpc
              containerPort: 7103
            - name: metrics
              containerPort: 9103
          # The gRPC health protocol: NOT_SERVING until the model is loaded
          # and again while draining, so readiness takes the pod out first.
          startupProbe:
            grpc:
              port: 7103
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 7103
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 7103
            periodSeconds: 20
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            # Lets endpoints and the orchestrator's DNS resolution drop the
            # pod before the server stops accepting calls.
            preStop:
              exec:
                command: ["sleep", "5"]
          # Measured VmRSS (tests/deploy/prometheus_scrape_test.py): 20 MiB idle, 21 MiB after a batch.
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
            - name: models
              mountPath: /models
              readOnly: true
      volumes:
        - name: tmp
          emptyDir: {}
        - name: models
          persistentVolumeClaim:
            claimName: grace-models
            readOnly: true
---
# Headless: DNS returns every ready pod, so dns:/// round_robin clients
# balance per call across replicas (a ClusterIP would pin one connection).
apiVersion: v1
kind: Service
metadata:
  name: grace-autoencoder
  labels:
    app.kubernetes.io/part-of: grace
    app.kubernetes.io/name: grace-autoencoder
    app.kubernetes.io/component: autoencoder
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: grace-autoencoder
  ports:
    - name: grpc
      port: 7103
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9103
      targetPort: metrics
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: grace-autoencoder
  labels:
    app.kubernetes.io/part-of: grace
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: grace-autoencoder
  minReplicas: 2
  maxReplicas: 10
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
  name: grace-autoencoder
  labels:
    app.kubernetes.io/part-of: grace
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: grace-autoencoder
