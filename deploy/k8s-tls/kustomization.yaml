# The base with mutual TLS on every hop and bearer tokens:
#   kubectl apply -k deploy/k8s-tls
# It needs six Secrets in the namespace, made by cert-manager
# (certificates.yaml: one Certificate per service and one for the probes)
# or from `grace certs --out certs --tokens`:
#   for s in gate llm autoencoder orchestrator; do
#     kubectl -n grace create secret generic grace-$s-tls --from-file=tls.crt=certs/$s.crt \
#       --from-file=tls.key=certs/$s.key --from-file=ca.crt=certs/ca.crt
#   done
#   kubectl -n grace create secret generic grace-probe-client-tls --from-file=tls.crt=certs/client.crt \
#     --from-file=tls.key=certs/client.key --from-file=ca.crt=certs/ca.crt
#   kubectl -n grace create secret generic grace-auth-tokens --from-file=tokens.txt=certs/tokens.txt
# (tokens.txt holds SHA-256 digests only; the tokens go to the clients.)
# A pod whose Secret is missing stays in ContainerCreating with an event
# naming it. Secret volumes are updated in place, and the services re-read
# certificates and tokens.txt when they change: rotation needs no restart.
#
# Probes: the kubelet's native gRPC probe cannot speak TLS, so the probes
# are exec probes running `grace health` inside the container over mTLS on
# loopback, with a client certificate that authenticates the connection but
# is in no token table (health only). A plaintext health port was not taken:
# the kubelet dials the pod IP, so such a port would be open to the network.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# `bases:` rather than a directory under resources: the kustomize inside
# Debian's kubectl 1.20 reads only that form.
bases:
  - ../k8s
patchesStrategicMerge:
  - tls-patch.yaml
