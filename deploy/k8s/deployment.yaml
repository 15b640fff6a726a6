# motionstyle-server replicas. Replicas share nothing: every pod has its own style store,
# and motionstyle::Client re-registers a style on a replica that answers NOT_FOUND for it
# (it remembers what it registered), so clients may land on any pod.
#
# The style store is an emptyDir per pod: styles survive a container restart (the pod's
# directory stays) but not a rescheduled pod, which is fine because clients re-register.
# For styles that must outlive pods (clients that registered long ago and forgot the
# files), use a StatefulSet with a volumeClaimTemplate instead of this emptyDir, or one
# ReadWriteMany PVC mounted by all pods (the store writes each entry atomically by rename
# and checks a checksum on load, so replicas sharing one directory see whole entries only).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: motionstyle
  labels: {app.kubernetes.io/name: motionstyle}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: motionstyle}
  strategy:
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: motionstyle}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001              # the style store volume is writable by the server
      # The server stops accepting RPCs on SIGTERM and gives running streams its grace
      # period (MOTIONSTYLE_GRACE_SECONDS); the pod's must be longer.
      terminationGracePeriodSeconds: 40
      containers:
        - name: server
          image: motionstyle:latest   # built with deploy/Dockerfile; pin a digest in production
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT: --listen 0.0.0.0:50051 --metrics 0.0.0.0:9090
          # --store /var/lib/motionstyle. The rest comes from the environment.
          env:
            - {name: MOTIONSTYLE_MAX_STREAMS, value: "64"}
            - {name: MOTIONSTYLE_CACHE_BYTES, value: "268435456"}   # 256 MiB of style banks
            - {name: MOTIONSTYLE_GRACE_SECONDS, value: "30"}
            - {name: MOTIONSTYLE_LOG_FORMAT, value: "json"}
            # Optional bearer token:
            # - name: MOTIONSTYLE_AUTH_TOKEN
            #   valueFrom: {secretKeyRef: {name: motionstyle, key: token}}
          ports:
            - {name: grpc, containerPort: 50051, protocol: TCP}
            - {name: metrics, containerPort: 9090, protocol: TCP}
          # Kubernetes' native gRPC probes (grpc.health.v1.Health/Check, GA since 1.27).
          # The server reports SERVING once the model is loaded and NOT_SERVING while it
          # drains on SIGTERM, so readiness takes a stopping pod out of the endpoints.
          startupProbe:
            grpc: {port: 50051}
            periodSeconds: 2
            failureThreshold: 30        # up to 60 s to load the model and the store
          readinessProbe:
            grpc: {port: 50051, service: motionstyle.v1.StyleService}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            # A stream is one core's worth of work only when it is as fast as possible; a
            # real-time 30 frames/s stream takes a few % of a core (64 fit on 2 cores).
            requests: {cpu: "2", memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}  # model + 256 MiB cache + 64 streams of a few MB
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: styles, mountPath: /var/lib/motionstyle}
      volumes:
        - name: styles
          emptyDir:
            sizeLimit: 1Gi
