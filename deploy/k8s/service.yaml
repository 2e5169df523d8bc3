# Two Services over the same pods, for the two ways of spreading calls
# (docs/deploy.md, "Load over replicas"): gRPC sends every call of a channel
# over one HTTP/2 connection, so a ClusterIP's per-connection balancing pins
# a client to one pod.
#  - motionprior: one virtual IP, for a gRPC-aware proxy or mesh that
#    balances per call (Envoy, Linkerd, Istio).
#  - motionprior-headless: DNS answers every ready pod's address, for clients
#    that balance themselves (dns:///motionprior-headless:50051 with the
#    round_robin policy).
apiVersion: v1
kind: Service
metadata:
  name: motionprior
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: kubernetes.io/h2c
---
apiVersion: v1
kind: Service
metadata:
  name: motionprior-headless
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: kubernetes.io/h2c
