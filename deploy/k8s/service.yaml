# Two Services over the same pods.
#
# gRPC keeps one long-lived HTTP/2 connection per channel, so a plain ClusterIP (an L4,
# per-connection balancer) sends all of one client's streams to one pod. Two ways out:
#  - motionstyle-headless: DNS returns every ready pod's address; clients balance per call
#    with gRPC's round_robin:
#      motionstyle-client --server dns:///motionstyle-headless.<ns>.svc.cluster.local:50051 --lb round_robin ...
#    (ClientOptions::load_balancing_policy = "round_robin" in the library). gRPC re-resolves
#    when connections drop; new pods are picked up on re-resolution.
#  - motionstyle: a normal ClusterIP, for clients that open many channels, for the metrics
#    port, or behind an L7 proxy that balances per stream (envoy.yaml).
apiVersion: v1
kind: Service
metadata:
  name: motionstyle-headless
  labels: {app.kubernetes.io/name: motionstyle}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: motionstyle}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc, appProtocol: kubernetes.io/h2c}
---
apiVersion: v1
kind: Service
metadata:
  name: motionstyle
  labels: {app.kubernetes.io/name: motionstyle}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: motionstyle}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc, appProtocol: kubernetes.io/h2c}
    - {name: metrics, port: 9090, targetPort: metrics}
