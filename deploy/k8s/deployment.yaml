# frameless serve as a Kubernetes Deployment: the image of deploy/Dockerfile, one pod per replica,
# each holding the Views of the sessions routed to it (ingress.yaml routes by session name).
#
# Sizing, measured (README, "Many sessions"): `serve --threads 2` holds 129 MiB with no session
# and about 162 MiB more per 1280x720 session (frameless mode: the View's framebuffer, pixel state
# and delta streams). --max-sessions 8 and --max-view-memory 1024 MiB bound what one pod takes, so
# the 2 GiB limit holds 8 such sessions with room for stills; the kernel never OOM-kills a pod
# that its own limits keep within it.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: frameless
  labels: {app.kubernetes.io/name: frameless}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: frameless}
  strategy:
    # A pod going away ends its sessions (their clients reconnect and the ring hands the session
    # to another pod): replace one pod at a time.
    rollingUpdate: {maxSurge: 1, maxUnavailable: 0}
  template:
    metadata:
      labels: {app.kubernetes.io/name: frameless}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      automountServiceAccountToken: false
      # SIGTERM closes every client with 1001 within a second.
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: frameless
          image: frameless:latest
          imagePullPolicy: IfNotPresent
          # The image's entrypoint is `frameless serve --bind 0.0.0.0 --port 8080 --web-root ...`.
          args:
            - --allow-origin=https://frameless.example.org
            - --threads=2
            - --max-sessions=8
            - --max-view-memory=1024
            # Every connection comes through the ingress controller's few addresses; the
            # controller bounds each client address (ingress.yaml).
            - --max-connections-per-address=512
          env:
            - name: FRAMELESS_TOKEN
              valueFrom:
                secretKeyRef: {name: frameless-token, key: token}
          ports:
            - {name: http, containerPort: 8080, protocol: TCP}
          resources:
            # Two render threads keep two cores busy while anything moves (and rest when nothing does).
            requests: {cpu: "2", memory: 1536Mi}
            limits: {cpu: "2", memory: 2Gi}
          # /healthz answers 503 while the scenes load (a 35-million-sphere scene takes seconds),
          # then 200: the startup probe waits for it, readiness keeps the pod out of the Service
          # until then, liveness restarts a server that stops answering.
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 2
            failureThreshold: 150
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
