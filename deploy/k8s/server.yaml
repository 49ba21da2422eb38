# umwelt-server on Kubernetes: its settings in a ConfigMap, recordings on a
# PersistentVolumeClaim, gRPC readiness and liveness probes, and a Service.
#
#   kubectl apply -f deploy/k8s/server.yaml
#   kubectl port-forward svc/umwelt-server 50051:50051
#
# One replica: a session lives in the memory of one server. Sessions are
# reached through the Service inside the cluster, in plaintext
# (--insecure-listen) so that the kubelet's gRPC probes (which speak no TLS)
# work; expose the server outside the cluster only with TLS, see
# docs/operations.md.
apiVersion: v1
kind: ConfigMap
metadata:
  name: umwelt-server
  labels:
    app.kubernetes.io/name: umwelt-server
data:
  # Passed to umwelt-server as flags (see `umwelt-server --help`).
  log-level: info
  max-sessions: "256"
  max-agents-per-session: "16"
  max-watchers-per-session: "32"
  max-tick-limit: "10000000"
  max-experiments-per-second: "100000"
  session-ttl: "600"
  keepalive-time: "60"
  max-connection-age: "0"
  drain-timeout: "30"
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: umwelt-recordings
  labels:
    app.kubernetes.io/name: umwelt-server
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: umwelt-server
  labels:
    app.kubernetes.io/name: umwelt-server
spec:
  replicas: 1
  # The volume is ReadWriteOnce and sessions are not shared between
  # servers: the old pod stops (draining) before the new one starts.
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: umwelt-server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: umwelt-server
    spec:
      # drain-timeout (30 s) plus the final grace of the calls.
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: umwelt-server
          image: umwelt:latest
          imagePullPolicy: IfNotPresent
          args:
            - --listen=0.0.0.0:50051
            - --insecure-listen
            - --record-dir=/var/lib/umwelt/recordings
            - --log-level=$(LOG_LEVEL)
            - --max-sessions=$(MAX_SESSIONS)
            - --max-agents-per-session=$(MAX_AGENTS_PER_SESSION)
            - --max-watchers-per-session=$(MAX_WATCHERS_PER_SESSION)
            - --max-tick-limit=$(MAX_TICK_LIMIT)
            - --max-experiments-per-second=$(MAX_EXPERIMENTS_PER_SECOND)
            - --session-ttl=$(SESSION_TTL)
            - --keepalive-time=$(KEEPALIVE_TIME)
            - --max-connection-age=$(MAX_CONNECTION_AGE)
            - --drain-timeout=$(DRAIN_TIMEOUT)
          env:
            - {name: LOG_LEVEL, valueFrom: {configMapKeyRef: {name: umwelt-server, key: log-level}}}
            - {name: MAX_SESSIONS, valueFrom: {configMapKeyRef: {name: umwelt-server, key: max-sessions}}}
            - name: MAX_AGENTS_PER_SESSION
              valueFrom: {configMapKeyRef: {name: umwelt-server, key: max-agents-per-session}}
            - name: MAX_WATCHERS_PER_SESSION
              valueFrom: {configMapKeyRef: {name: umwelt-server, key: max-watchers-per-session}}
            - {name: MAX_TICK_LIMIT, valueFrom: {configMapKeyRef: {name: umwelt-server, key: max-tick-limit}}}
            - name: MAX_EXPERIMENTS_PER_SECOND
              valueFrom: {configMapKeyRef: {name: umwelt-server, key: max-experiments-per-second}}
            - {name: SESSION_TTL, valueFrom: {configMapKeyRef: {name: umwelt-server, key: session-ttl}}}
            - {name: KEEPALIVE_TIME, valueFrom: {configMapKeyRef: {name: umwelt-server, key: keepalive-time}}}
            - name: MAX_CONNECTION_AGE
              valueFrom: {configMapKeyRef: {name: umwelt-server, key: max-connection-age}}
            - {name: DRAIN_TIMEOUT, valueFrom: {configMapKeyRef: {name: umwelt-server, key: drain-timeout}}}
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          # grpc.health.v1: NOT_SERVING from the first moment of a drain,
          # so the pod leaves the Service before its sessions end.
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 1
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 5
            periodSeconds: 20
            failureThreshold: 3
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: recordings
              mountPath: /var/lib/umwelt/recordings
      volumes:
        - name: recordings
          persistentVolumeClaim:
            claimName: umwelt-recordings
---
apiVersion: v1
kind: Service
metadata:
  name: umwelt-server
  labels:
    app.kubernetes.io/name: umwelt-server
spec:
  selector:
    app.kubernetes.io/name: umwelt-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
