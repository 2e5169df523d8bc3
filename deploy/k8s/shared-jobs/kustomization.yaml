# Completion jobs on several stateless replicas sharing a PostgreSQL job store
# (docs/deploy.md, "Completion jobs"), instead of completion.yaml's one-replica
# StatefulSet with an SQLite file: the StatefulSet is deleted and a Deployment
# of the same name takes its place, with the Service motionprior-completion
# (unchanged, headless) in front and a PodDisruptionBudget. The database is
# yours (a managed PostgreSQL or an operator's); its URL comes from the Secret
# motionprior-postgres, key url (secrets.example.yaml). Enable it under
# "components:" in ../kustomization.yaml, before tls when both are on (tls
# then patches this Deployment).
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
resources:
  - deployment.yaml
  - pdb.yaml
patches:
  - path: delete-statefulset.yaml
