# The pods behind one name for the ingress controller (which balances over the endpoints itself,
# by session name: ingress.yaml).
apiVersion: v1
kind: Service
metadata:
  name: frameless
  labels: {app.kubernetes.io/name: frameless}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: frameless}
  ports:
    - {name: http, port: 80, targetPort: http, protocol: TCP}
