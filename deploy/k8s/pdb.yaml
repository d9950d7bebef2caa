# Voluntary disruptions (node drains) take one pod at a time, as each ends its sessions.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: frameless
  labels: {app.kubernetes.io/name: frameless}
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: frameless}
