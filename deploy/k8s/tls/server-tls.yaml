# A JSON patch (RFC 6902) of container 0 in either workload. --allow-insecure
# stays: with a certificate the gRPC port is TLS regardless, and the flag is
# what lets the plain-HTTP metrics port listen off loopback for Prometheus.
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: --tls-cert=/etc/motionprior/tls/tls.crt
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: --tls-key=/etc/motionprior/tls/tls.key
- op: add
  path: /spec/template/spec/volumes/-
  value:
    name: tls
    secret:
      secretName: motionprior-tls
      defaultMode: 0440
- op: add
  path: /spec/template/spec/containers/0/volumeMounts/-
  value:
    name: tls
    mountPath: /etc/motionprior/tls
    readOnly: true
# The certificate must name "motionprior" (besides the Services' DNS names)
# for the probes' --tls-server-name. The overall health ("") is NOT_SERVING
# both while the model loads and while the server drains, which is what each
# probe needs to see. With --tls-client-ca the probes need --cert and --key.
- op: replace
  path: /spec/template/spec/containers/0/startupProbe
  value:
    exec:
      command: [motionprior, --target=127.0.0.1:50051, --timeout-s=2, --tls, --ca=/etc/motionprior/tls/ca.crt,
                --tls-server-name=motionprior, health]
    periodSeconds: 2
    timeoutSeconds: 3
    failureThreshold: 90
- op: replace
  path: /spec/template/spec/containers/0/readinessProbe
  value:
    exec:
      command: [motionprior, --target=127.0.0.1:50051, --timeout-s=2, --tls, --ca=/etc/motionprior/tls/ca.crt,
                --tls-server-name=motionprior, health]
    periodSeconds: 5
    timeoutSeconds: 3
    failureThreshold: 2
- op: replace
  path: /spec/template/spec/containers/0/livenessProbe
  value:
    exec:
      command: [motionprior, --target=127.0.0.1:50051, --timeout-s=2, --tls, --ca=/etc/motionprior/tls/ca.crt,
                --tls-server-name=motionprior, health]
    periodSeconds: 10
    timeoutSeconds: 5
    failureThreshold: 3
