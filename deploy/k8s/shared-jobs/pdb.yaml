# Node drains take one completion replica at a time. A drained replica's
# running job is interrupted after the drain (shutdown_grace_s) and left
# queued; another replica claims it at once and runs it from the start (an
# interrupted run does not count against completion.max_attempts).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: motionprior-completion
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: completion
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: motionprior
      app.kubernetes.io/component: completion
