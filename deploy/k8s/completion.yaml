# The MotionCompletion service (completion jobs), by default. A job lives in
# one server's SQLite file, and the server refuses a second process on the
# same file, so jobs have exactly one home: this single replica with its own
# volume. A StatefulSet, not a Deployment: it replaces the pod only after the
# old one is gone, so the file never has two servers, and it keeps the volume
# across restarts (jobs resume). The shared-jobs component replaces it with
# a Deployment of several replicas on a PostgreSQL job store (the Service
# stays). Clients send every MotionCompletion call (Complete, GetJob,
# WaitJob, ...) to motionprior-completion:50051; MotionPrior calls go to the
# Deployment motionprior.
apiVersion: v1
kind: Service
metadata:
  name: motionprior-completion
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: completion
spec:
  # Headless: the StatefulSet's governing Service; its DNS name answers the
  # one pod's address (with shared-jobs, every ready replica's: any of them
  # serves any job, so pick_first clients may take whichever they get).
  clusterIP: None
  selector:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: completion
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: kubernetes.io/h2c
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: motionprior-completion
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: completion
spec:
  serviceName: motionprior-completion
  replicas: 1  # one job store, one server (above); do not scale
  selector:
    matchLabels:
      app.kubernetes.io/name: motionprior
      app.kubernetes.io/component: completion
  template:
    metadata:
      labels:
        app.kubernetes.io/name: motionprior
        app.kubernetes.io/component: completion
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # preStop (5 s) + drain (shutdown_grace_s 20) + 5 s. A job still running
      # then is interrupted and runs again after the restart
      # (completion.max_attempts).
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001  # the volume is writable by the server's group
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          image: motionprior
          imagePullPolicy: IfNotPresent
          command: [motionprior-server]
          # One request worker (GetJobResult decodes) and one completion job
          # of 2 threads at a time: 3 cores, the CPU limit.
          args:
            - --allow-insecure
            - --config=/etc/motionprior/config/server.json
            - --token-file=/etc/motionprior/tokens/tokens
            - --metrics-address=0.0.0.0:9090
            - --job-store=/var/lib/motionprior/jobs.sqlite
            - --workers=1
            - --torch-threads=1
            - --completion-workers=1
            - --completion-torch-threads=2
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9090
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "3"
              memory: 2Gi
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 90
          readinessProbe:
            grpc:
              port: 50051
              service: motionprior.v1.MotionCompletion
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
            preStop:
              exec:
                command: [sleep, "5"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: jobs
              mountPath: /var/lib/motionprior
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
  volumeClaimTemplates:
    - metadata:
        name: jobs
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 10Gi
