# A strategic merge patch with $patch: delete drops the resource it names from
# the build (kustomize's way to remove a base resource). `kubectl apply -k`
# does not prune: on a cluster that ran the StatefulSet, delete it yourself
# (kubectl delete statefulset motionprior-completion), or its pod, with the
# same labels, stays behind the Service with its own SQLite jobs. Its claim,
# jobs-motionprior-completion-0, is kept until you delete it too.
$patch: delete
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: motionprior-completion
