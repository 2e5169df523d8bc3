# Scales the MotionPrior replicas on CPU (of the 2-core request). New pods
# get calls from a per-call proxy at once, from round_robin clients only once
# they resolve the headless name again (docs/deploy.md, "Load over replicas").
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: motionprior
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: motionprior
  minReplicas: 2
  maxReplicas: 6
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    # Removing a replica breaks its clients' connections (they reconnect
    # elsewhere); only after 5 minutes of lower load.
    scaleDown:
      stabilizationWindowSeconds: 300
