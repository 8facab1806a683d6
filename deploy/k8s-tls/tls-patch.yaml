# Mutual TLS, tokens and TLS health probes for the four Deployments (see kustomization.yaml).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-gate
spec:
  template:
    spec:
      containers:
        - name: gate
          env:
            - name: GRACE_TLS_CERT
              value: /certs/tls.crt
            - name: GRACE_TLS_KEY
              value: /certs/tls.key
            - name: GRACE_TLS_CLIENT_CA
              value: /certs/ca.crt
            - name: GRACE_AUTH_TOKENS
              value: /auth/tokens.txt
          startupProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-gate"]
            timeoutSeconds: 3
          readinessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-gate"]
            timeoutSeconds: 3
          livenessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-gate"]
            timeoutSeconds: 3
          volumeMounts:
            - name: tls
              mountPath: /certs
              readOnly: true
            - name: auth-tokens
              mountPath: /auth
              readOnly: true
            - name: probe-client
              mountPath: /probe
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: grace-gate-tls
        - name: auth-tokens
          secret:
            secretName: grace-auth-tokens
        - name: probe-client
          secret:
            secretName: grace-probe-client-tls
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-llm
spec:
  template:
    spec:
      containers:
        - name: llm
          env:
            - name: GRACE_TLS_CERT
              value: /certs/tls.crt
            - name: GRACE_TLS_KEY
              value: /certs/tls.key
            - name: GRACE_TLS_CLIENT_CA
              value: /certs/ca.crt
            - name: GRACE_AUTH_TOKENS
              value: /auth/tokens.txt
          startupProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-llm"]
            timeoutSeconds: 3
          readinessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-llm"]
            timeoutSeconds: 3
          livenessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-llm"]
            timeoutSeconds: 3
          volumeMounts:
            - name: tls
              mountPath: /certs
              readOnly: true
            - name: auth-tokens
              mountPath: /auth
              readOnly: true
            - name: probe-client
              mountPath: /probe
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: grace-llm-tls
        - name: auth-tokens
          secret:
            secretName: grace-auth-tokens
        - name: probe-client
          secret:
            secretName: grace-probe-client-tls
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-autoencoder
spec:
  template:
    spec:
      containers:
        - name: autoencoder
          env:
            - name: GRACE_TLS_CERT
              value: /certs/tls.crt
            - name: GRACE_TLS_KEY
              value: /certs/tls.key
            - name: GRACE_TLS_CLIENT_CA
              value: /certs/ca.crt
            - name: GRACE_AUTH_TOKENS
              value: /auth/tokens.txt
          startupProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-autoencoder"]
            timeoutSeconds: 3
          readinessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-autoencoder"]
            timeoutSeconds: 3
          livenessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-autoencoder"]
            timeoutSeconds: 3
          volumeMounts:
            - name: tls
              mountPath: /certs
              readOnly: true
            - name: auth-tokens
              mountPath: /auth
              readOnly: true
            - name: probe-client
              mountPath: /probe
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: grace-autoencoder-tls
        - name: auth-tokens
          secret:
            secretName: grace-auth-tokens
        - name: probe-client
          secret:
            secretName: grace-probe-client-tls
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grace-orchestrator
spec:
  template:
    spec:
      containers:
        - name: orchestrator
          env:
            - name: GRACE_TLS_CERT
              value: /certs/tls.crt
            - name: GRACE_TLS_KEY
              value: /certs/tls.key
            - name: GRACE_TLS_CLIENT_CA
              value: /certs/ca.crt
            - name: GRACE_AUTH_TOKENS
              value: /auth/tokens.txt
            - name: GRACE_TLS_CA
              value: /certs/ca.crt
            - name: GRACE_TLS_CLIENT_CERT
              value: /certs/tls.crt
            - name: GRACE_TLS_CLIENT_KEY
              value: /certs/tls.key
          startupProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-orchestrator"]
            timeoutSeconds: 3
          readinessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-orchestrator"]
            timeoutSeconds: 3
          livenessProbe:
            grpc: null
            exec:
              command: ["grace", "health", "--quiet", "--tls-ca", "/certs/ca.crt",
                        "--tls-client-cert", "/probe/tls.crt", "--tls-client-key", "/probe/tls.key",
                        "--tls-server-name", "grace-orchestrator"]
            timeoutSeconds: 3
          volumeMounts:
            - name: tls
              mountPath: /certs
              readOnly: true
            - name: auth-tokens
              mountPath: /auth
              readOnly: true
            - name: probe-client
              mountPath: /probe
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: grace-orchestrator-tls
        - name: auth-tokens
          secret:
            secretName: grace-auth-tokens
        - name: probe-client
          secret:
            secretName: grace-probe-client-tls
