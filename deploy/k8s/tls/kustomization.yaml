# TLS at the server (docs/deploy.md, "TLS"): both workloads serve TLS with the
# motionprior-tls Secret instead of plaintext, and their probes become exec
# probes of the CLI, because the kubelet's native gRPC probe speaks plaintext
# only. Enable it under "components:" in ../kustomization.yaml, after
# shared-jobs when both are on: the second patch takes whichever apps/v1
# workload is named motionprior-completion when this component is applied
# (the StatefulSet, or the shared-jobs Deployment if that came first).
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
patches:
  - path: server-tls.yaml
    target:
      kind: Deployment
      name: motionprior
  - path: server-tls.yaml
    target:
      group: apps
      name: motionprior-completion
