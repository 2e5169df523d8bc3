# MotionCompletion on stateless replicas: every replica answers every job call
# for every job, and idle workers on all of them claim queued jobs from the
# PostgreSQL database with a lease (docs/api.md, "Replicas"). A job is not
# tied to the replica that accepted it, so clients may reach any replica, and
# the count can change; a fixed count rather than an HPA, because removing a
# replica interrupts its running job, which then runs again from the start.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: motionprior-completion
  labels:
    app.kubernetes.io/name: motionprior
    app.kubernetes.io/component: completion
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: motionprior
      app.kubernetes.io/component: completion
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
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
      # then is left queued and another replica runs it again at once.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          image: motionprior
          imagePullPolicy: IfNotPresent
          command: [motionprior-server]
          # The libpq URL, password included, from the Secret; Kubernetes
          # expands $(MOTIONPRIOR_JOB_STORE) in args (the pod spec shows only
          # the reference, the server's logs show the password as ***).
          env:
            - name: MOTIONPRIOR_JOB_STORE
              valueFrom:
                secretKeyRef:
                  name: motionprior-postgres
                  key: url
          # One request worker (GetJobResult decodes) and one completion job
          # of 2 threads at a time per replica: 3 cores, the CPU limit.
          args:
            - --allow-insecure
            - --config=/etc/motionprior/config/server.json
            - --token-file=/etc/motionprior/tokens/tokens
            - --metrics-address=0.0.0.0:9090
            - --job-store=$(MOTIONPRIOR_JOB_STORE)
            - --lease-s=10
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
