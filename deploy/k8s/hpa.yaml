# Scale on CPU: stylisation is CPU-bound and every stream runs on the server's cores.
# Streams are long-lived, so new pods take only new streams: clients that use round_robin
# over the headless Service spread their next streams onto them; existing streams stay.
# Scale-down is slow so running streams are not cut often (a stopping pod drains them
# within terminationGracePeriodSeconds).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: motionstyle
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: motionstyle
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 65}
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies: [{type: Percent, value: 100, periodSeconds: 30}]
    scaleDown:
      stabilizationWindowSeconds: 300
      policies: [{type: Pods, value: 1, periodSeconds: 120}]
