# Optional: Envoy as an L7 gRPC proxy in front of the pods, for clients that cannot do
# client-side balancing (a game engine's gRPC that only does pick_first). Envoy balances
# per stream (each Stylize stream is one HTTP/2 request), so one client connection spreads
# over all pods. It finds the pods through the headless Service (STRICT_DNS) and health-
# checks them with grpc.health.v1.
#
# Run it as a Deployment with this file as a ConfigMap, exposed by its own Service on 50051:
#   kubectl create configmap motionstyle-envoy --from-file=envoy.yaml=deploy/k8s/envoy.yaml
# and point clients at it. The style re-registration still works through the proxy: a
# NOT_FOUND from a pod reaches the client, which registers and retries (possibly on
# another pod, which is fine: registering is idempotent).
static_resources:
  listeners:
    - name: grpc
      address: {socket_address: {address: 0.0.0.0, port_value: 50051}}
      filter_chains:
        - filters:
            - name: envoy.filters.network.http_connection_manager
              typed_config:
                "@type": type.googleapis.com/envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager
                stat_prefix: motionstyle
                codec_type: AUTO
                # Streams are long: no idle or stream timeout cuts a game's session.
                stream_idle_timeout: 0s
                route_config:
                  name: local
                  virtual_hosts:
                    - name: motionstyle
                      domains: ["*"]
                      routes:
                        - match: {prefix: "/"}
                          route: {cluster: motionstyle, timeout: 0s}
                http_filters:
                  - name: envoy.filters.http.router
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.router.v3.Router
  clusters:
    - name: motionstyle
      type: STRICT_DNS
      dns_refresh_rate: 5s
      lb_policy: LEAST_REQUEST        # fewest active streams first
      typed_extension_protocol_options:
        envoy.extensions.upstreams.http.v3.HttpProtocolOptions:
          "@type": type.googleapis.com/envoy.extensions.upstreams.http.v3.HttpProtocolOptions
          explicit_http_config:
            http2_protocol_options:
              max_concurrent_streams: 1000
      load_assignment:
        cluster_name: motionstyle
        endpoints:
          - lb_endpoints:
              - endpoint:
                  address:
                    socket_address: {address: motionstyle-headless, port_value: 50051}
      health_checks:
        - timeout: 2s
          interval: 5s
          unhealthy_threshold: 2
          healthy_threshold: 1
          grpc_health_check: {service_name: motionstyle.v1.StyleService}
