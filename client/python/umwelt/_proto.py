"""The generated umwelt.v1 modules, with an error that says how to get them.

The stubs are generated from proto/ when the package is built (setup.py's
build_py); a source checkout has none.
"""

__all__ = ["recording_pb2", "recording_pb2_grpc", "session_pb2", "umwelt_pb2",
           "umwelt_pb2_grpc", "world_pb2"]

try:
    from umwelt.v1 import (  # noqa: F401  (re-exported)
        recording_pb2,
        recording_pb2_grpc,
        session_pb2,
        umwelt_pb2,
        umwelt_pb2_grpc,
        world_pb2,
    )
except ImportError as error:  # pragma: no cover - depends on how it was installed
    raise ImportError(
        f"umwelt: cannot import the generated gRPC stubs umwelt.v1 ({error}). They are made "
        "when the package is built: install it with `pip install --no-build-isolation "
        "./client/python` into a venv made with `python3 -m venv --system-site-packages`, or "
        "build the CMake target umwelt_python_stubs and put <build>/client/python/lib first "
        "on sys.path. Debian's python3-grpcio and python3-protobuf must be importable."
    ) from error
