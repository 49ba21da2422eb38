version: v2
modules:
  - path: .
lint:
  use:
    - STANDARD
  ignore:
    # A local copy of gRPC's own health protocol (Debian ships none); its names are gRPC's.
    - grpc/health/v1/health.proto
breaking:
  use:
    - FILE
