# TLS and routing for ingress-nginx: every client of a session must reach the pod holding its View,
# so requests hash on the session name (the `session` query argument) on a consistent ring, as
# deploy/nginx/frameless.conf.template does outside a cluster; a pod leaving moves only its own
# sessions. Requests with no session name (private sessions) share the empty key and land on one
# pod: name sessions (`/?session=NAME`), or map the key in the controller's ConfigMap
# (http-snippet: `map $arg_session $frameless_route { '' $request_id; default $arg_session; }` and
# upstream-hash-by "$frameless_route").
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: frameless
  labels: {app.kubernetes.io/name: frameless}
  annotations:
    nginx.ingress.kubernetes.io/upstream-hash-by: "$arg_session"
    # WebSocket streams: a viewer may watch a still picture for an hour; deltas must not wait in a buffer.
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-buffering: "off"
    # Client messages are at most 64 KiB; nothing else is uploaded.
    nginx.ingress.kubernetes.io/proxy-body-size: "64k"
    # serve's per-address limit sees only the controller: bound each client address here.
    nginx.ingress.kubernetes.io/limit-connections: "32"
    nginx.ingress.kubernetes.io/ssl-redirect: "true"
spec:
  ingressClassName: nginx
  tls:
    - hosts: [frameless.example.org]
      secretName: frameless-tls
  rules:
    - host: frameless.example.org
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: frameless
                port: {name: http}
