# The LLM backend's API key, mounted as a file into the llm pods
# (GRACE_API_KEY_FILE). Leave it empty for vLLM / llama.cpp servers that
# need none. Set it without committing the key:
#   kubectl -n grace create secret generic grace-llm-api-key \
#     --from-literal=api-key="$OPENAI_API_KEY" --dry-run=client -o yaml | kubectl apply -f -
apiVersion: v1
kind: Secret
metadata:
  name: grace-llm-api-key
  labels:
    app.kubernetes.io/part-of: grace
type: Opaque
stringData:
  api-key: ""
