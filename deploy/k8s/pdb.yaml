# Voluntary disruptions (node drains) take one MotionPrior replica at a time
# and never the last one. The completion StatefulSet has no budget: with one
# replica a budget either blocks every drain or allows what it would anyway
# (the shared-jobs component's replicas have one, shared-jobs/pdb.yaml).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: motionprior
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: motionprior
      app.kubernetes.io/component: prior
