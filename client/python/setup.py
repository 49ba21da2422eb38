"""Builds the Python package `umwelt` from a clone of the repository.

The gRPC stubs (umwelt/v1/*_pb2.py, *_pb2_grpc.py) are generated from the
clone's proto/ when the package is built, by protoc and grpc_python_plugin
(Debian's protobuf-compiler and protobuf-compiler-grpc); they are never
committed. Installed offline into a venv that sees Debian's packages:

    python3 -m venv --system-site-packages venv
    venv/bin/pip install --no-build-isolation ./client/python

Environment: UMWELT_PROTO_DIR (default: ../../proto beside this file),
PROTOC and GRPC_PYTHON_PLUGIN (default: found on PATH).
"""

import os
import re
import shutil
import subprocess

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
PROTOS = ("umwelt/v1/world.proto", "umwelt/v1/session.proto",
          "umwelt/v1/umwelt.proto", "umwelt/v1/recording.proto")


def proto_path():
    """Where umwelt/v1/*.proto should be: $UMWELT_PROTO_DIR, else the clone's."""
    return os.path.abspath(os.environ.get("UMWELT_PROTO_DIR")
                           or os.path.join(HERE, "..", "..", "proto"))


def proto_dir():
    """The folder holding umwelt/v1/*.proto; SystemExit saying how to point
    at it otherwise."""
    path = proto_path()
    missing = [p for p in PROTOS if not os.path.isfile(os.path.join(path, p))]
    if missing:
        raise SystemExit(f"umwelt: cannot generate the gRPC stubs: {path} lacks "
                         f"{', '.join(missing)}; build from a clone of the repository "
                         "(client/python beside proto/) or set UMWELT_PROTO_DIR")
    return path


def tool(variable, name, package):
    """The path of a build tool: $variable, else `name` on PATH."""
    path = os.environ.get(variable) or shutil.which(name)
    if not path or not os.access(path, os.X_OK):
        raise SystemExit(f"umwelt: {name} not found (set {variable} or install Debian's "
                         f"{package}: deploy/install-deps.sh)")
    return path


def project_version(root):
    """The release in the top CMakeLists.txt (project(umwelt VERSION x.y.z))."""
    try:
        with open(os.path.join(root, "CMakeLists.txt"), encoding="utf-8") as f:
            found = re.search(r"project\(umwelt\s+VERSION\s+([0-9.]+)", f.read())
    except OSError:
        found = None
    return found.group(1) if found else "0+unknown"


SOURCE_ROOT = os.path.dirname(proto_path())
VERSION = project_version(SOURCE_ROOT)


class BuildPyWithStubs(build_py):
    """build_py that also writes the gRPC stubs and umwelt/_build_info.py
    into the build directory."""

    def run(self):
        super().run()
        out = os.path.abspath(self.build_lib)
        protos = proto_dir()
        protoc = tool("PROTOC", "protoc", "protobuf-compiler")
        plugin = tool("GRPC_PYTHON_PLUGIN", "grpc_python_plugin", "protobuf-compiler-grpc")
        command = [protoc, f"--proto_path={protos}", f"--python_out={out}",
                   f"--grpc_python_out={out}", f"--plugin=protoc-gen-grpc_python={plugin}",
                   *PROTOS]
        self.announce("generating the umwelt.v1 stubs: " + " ".join(command), level=2)
        subprocess.run(command, check=True)
        with open(os.path.join(out, "umwelt", "v1", "__init__.py"), "w", encoding="utf-8") as f:
            f.write('"""The umwelt.v1 protocol: stubs generated from proto/ at build time."""\n')
        with open(os.path.join(out, "umwelt", "_build_info.py"), "w", encoding="utf-8") as f:
            f.write('"""Written by setup.py when the package was built."""\n'
                    f"VERSION = {VERSION!r}\n"
                    "# The clone it was built from: its build/bin/umwelt-server is\n"
                    "# one place the embedded server is looked for.\n"
                    f"SOURCE_ROOT = {SOURCE_ROOT!r}\n")


setup(
    name="umwelt",
    version=VERSION,
    description="Python client and Gymnasium/PettingZoo environments for the Umwelt maze server",
    long_description=("A client of the umwelt.v1 gRPC protocol (sessions, agents with "
                      "exactly-once experiments and resumption, tick streams, recordings) "
                      "and Gymnasium and PettingZoo environments over it; see docs/python.md."),
    packages=["umwelt", "umwelt.envs"],
    python_requires=">=3.9",
    install_requires=["grpcio>=1.51", "protobuf>=3.20", "numpy>=1.21"],
    extras_require={"gymnasium": ["gymnasium>=1.0"], "pettingzoo": ["pettingzoo>=1.24"]},
    cmdclass={"build_py": BuildPyWithStubs},
    zip_safe=False,
)
