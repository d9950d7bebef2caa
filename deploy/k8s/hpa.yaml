# More pods when the sessions crowd them. The figure is serve's own gauge frameless_sessions_active
# (/metrics), averaged over the pods, served to the autoscaler as a Pods metric by an adapter such
# as prometheus-adapter (which must list it); CPU alone would mislead, as a pod whose views have
# converged rests at under 1% of a core however many sessions it holds. Scaling down is slow and
# one pod at a time: a pod removed ends its sessions.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: frameless
  labels: {app.kubernetes.io/name: frameless}
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: frameless}
  minReplicas: 2
  maxReplicas: 16
  metrics:
    - type: Pods
      pods:
        metric: {name: frameless_sessions_active}
        # Half of --max-sessions: a new pod is ready before the others refuse sessions.
        target: {type: AverageValue, averageValue: "4"}
  behavior:
    scaleUp:
      policies: [{type: Pods, value: 2, periodSeconds: 60}]
    scaleDown:
      stabilizationWindowSeconds: 600
      policies: [{type: Pods, value: 1, periodSeconds: 300}]
