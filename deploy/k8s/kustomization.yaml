# motionprior on Kubernetes (docs/deploy.md, "Kubernetes"):
#   kubectl create secret generic motionprior-tokens --from-file=tokens=tokens.txt
#   kubectl apply -k deploy/k8s
# Components (uncomment; this order when both are on):
#  - shared-jobs: completion on several replicas sharing a PostgreSQL job
#    store instead of one StatefulSet with an SQLite file; needs the
#    motionprior-postgres Secret (secrets.example.yaml) and a database.
#  - tls: TLS at the server instead of plaintext inside the cluster; needs
#    the motionprior-tls Secret.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: motionprior
resources:
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
  - completion.yaml
# The server reads its config at start only; a generated name with the
# content's hash makes every config change roll the pods.
configMapGenerator:
  - name: motionprior-config
    files:
      - server.json
images:
  - name: motionprior
    newTag: 0.1.0
# components:
#   - shared-jobs
#   - tls
