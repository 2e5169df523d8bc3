# TLS at the server (docs/deploy.md, "TLS"): both workloads serve TLS with the
# motionprior-tls Secret instead of plaintext, and their probes become exec
# probes of the CLI, because the kubelet's native gRPC probe speaks plaintext
# only. Enable it under "components:" in ../kustomization.yaml.
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
patches:
  - path: server-tls.yaml
    target:
      kind: Deployment
      name: motionprior
  - path: server-tls.yaml
    target:
      kind: StatefulSet
      name: motionprior-completion
