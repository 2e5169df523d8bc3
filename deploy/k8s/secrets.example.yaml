# The Secrets the workloads mount, with the keys they read. Not part of
# kustomization.yaml, so that no placeholder credential is ever applied: make
# the real ones from files (docs/deploy.md, "Secrets"):
#   kubectl create secret generic motionprior-tokens --from-file=tokens=tokens.txt
#   kubectl create secret generic motionprior-tls --from-file=tls.crt --from-file=tls.key --from-file=ca.crt
#   kubectl create secret generic motionprior-postgres --from-literal=url='postgresql://...'
# (cert-manager's Certificate writes motionprior-tls with these three keys.)
apiVersion: v1
kind: Secret
metadata:
  name: motionprior-tokens
type: Opaque
stringData:
  # --token-file: one line per token, "sha256:<hex SHA-256 of the token> <principal> <scope>[,<scope>]"
  # with scopes read, submit, admin (docs/api.md, "Token auth").
  tokens: |
    sha256:<64 hex digits> alice read,submit
---
apiVersion: v1
kind: Secret
metadata:
  name: motionprior-tls
type: kubernetes.io/tls
stringData:
  tls.crt: "<the server's certificate chain, PEM>"
  tls.key: "<its private key, PEM>"
  ca.crt: "<the CA that signed it, PEM: the probes' exec health check trusts it>"
---
# Only with the shared-jobs component: the job store of every completion
# replica, a libpq URL (docs/deploy.md, "Completion jobs"). The role creates
# and migrates the tables (docs/deploy.md says which privileges it needs).
apiVersion: v1
kind: Secret
metadata:
  name: motionprior-postgres
type: Opaque
stringData:
  url: "postgresql://motionprior:<password>@<host>:5432/motionprior?sslmode=require"
