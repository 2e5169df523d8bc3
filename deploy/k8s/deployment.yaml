# The MotionPrior service (Encode, Decode, Sample, GetModelInfo) on stateless
# replicas that hpa.yaml scales. These pods keep completion jobs in memory
# (server.json: completion.store ""), so clients send MotionCompletion calls
# to motionprior-completion instead (completion.yaml, or the shared-jobs
# component's replicas; docs/deploy.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: motionprior
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: prior
spec:
  # No replicas field: hpa.yaml owns the count, and one here would reset it
  # on every kubectl apply.
  selector:
    matchLabels:
      app.kubernetes.io/name: motionprior
      app.kubernetes.io/component: prior
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0  # a rollout never serves with fewer replicas
  template:
    metadata:
      labels:
        app.kubernetes.io/name: motionprior
        app.kubernetes.io/component: prior
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # preStop (5 s) + the server's drain (server.json: shutdown_grace_s 20)
      # + 5 s to exit; past it the kubelet sends SIGKILL.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          image: motionprior
          imagePullPolicy: IfNotPresent
          command: [motionprior-server]
          # --allow-insecure: plaintext gRPC inside the cluster (the kubelet's
          # gRPC probes speak nothing else; the tls component adds a
          # certificate) and the metrics port, plain HTTP, open to Prometheus.
          # Workers x torch threads (2 x 1) plus the completion worker's
          # thread (1 x 1) are the 3 cores of the CPU limit; without explicit
          # values the server sizes itself by the node's cores, not the limit.
          args:
            - --allow-insecure
            - --config=/etc/motionprior/config/server.json
            - --token-file=/etc/motionprior/tokens/tokens
            - --metrics-address=0.0.0.0:9090
            - --workers=2
            - --torch-threads=1
            - --large-workers=1
            - --completion-workers=1
            - --completion-torch-threads=1
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9090
          # Requests reserve the request workers' cores; the limit adds the
          # completion worker's (niceness 10, idle unless a job is sent here).
          # Memory: ~230 MB idle, ~380 MB at a peak of large Encodes
          # (docs/api.md, "Memory"), plus messages of up to 64 MiB queued.
          resources:
            requests:
              cpu: "2"
              memory: 768Mi
            limits:
              cpu: "3"
              memory: 1536Mi
          # The server listens at once and reports NOT_SERVING until the model
          # is loaded: up to 3 minutes here before liveness takes over.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 90
          # NOT_SERVING while draining takes the pod out of the Services.
          readinessProbe:
            grpc:
              port: 50051
              service: motionprior.v1.MotionPrior
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          lifecycle:
            # Endpoints and clients' resolvers learn of the deletion
            # asynchronously; the server keeps accepting for 5 s more before
            # SIGTERM starts its drain, so no new call meets a closed port.
            preStop:
              exec:
                command: [sleep, "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: config
              mountPath: /etc/motionprior/config
              readOnly: true
            - name: tokens
              mountPath: /etc/motionprior/tokens
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: motionprior-config
        - name: tokens
          secret:
            secretName: motionprior-tokens
            defaultMode: 0440
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
