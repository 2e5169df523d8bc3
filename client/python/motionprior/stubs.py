"""The generated protobuf and gRPC modules of motionprior.v1, made on demand.

The stubs are generated, never committed: protoc runs once per version of the .proto files (and of the protobuf
runtime) into a folder named by their hash under $MOTIONPRIOR_STUBS_DIR (default client/python/build/stubs), so a
changed proto can never be served by stale stubs and two processes generating at once cannot see each other's half
written files (each generates into a temporary folder and renames it into place).

    PYTHONPATH=client/python /usr/bin/python3 -m motionprior     # generate ahead of time, print where

Generated with the system protoc and grpc_python_plugin (Debian's protobuf-compiler and protobuf-compiler-grpc, the
same protobuf 3.21 / gRPC 1.51 as python3-protobuf and python3-grpcio), not python3-grpc-tools: bookworm's is 1.14,
whose bundled protoc 3.6 writes modules that the protobuf 4.21 runtime refuses ("Descriptors cannot be created
directly ... regenerate with protoc >= 3.19").
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

import google.protobuf

REPO_ROOT = Path(__file__).resolve().parents[3]
PROTO_ROOT = REPO_ROOT / "proto"
PROTO_FILE = "motionprior/v1/motion_prior.proto"
HEALTH_FILE = "grpc/health/v1/health.proto"
# Where Debian's grpc-proto (and a source install) put health.proto; proto/CMakeLists.txt looks in the same places.
GRPC_PROTO_ROOTS = (Path("/usr/share/grpc-proto"), Path("/usr/local/share/grpc-proto"))
# google/protobuf/*.proto, for imports of the well-known types.
PROTOBUF_INCLUDE = Path("/usr/include")
DEFAULT_STUBS_DIR = REPO_ROOT / "client" / "python" / "build" / "stubs"


class Stubs(NamedTuple):
    """The generated modules: messages and service stubs of motionprior.v1, and grpc.health.v1's messages."""

    pb2: ModuleType
    pb2_grpc: ModuleType
    health_pb2: ModuleType


def stubs_root() -> Path:
    return Path(os.environ.get("MOTIONPRIOR_STUBS_DIR", DEFAULT_STUBS_DIR))


def _health_root() -> Path:
    for root in GRPC_PROTO_ROOTS:
        if (root / HEALTH_FILE).is_file():
            return root
    searched = ", ".join(map(str, GRPC_PROTO_ROOTS))
    raise RuntimeError(f"{HEALTH_FILE} not found in {searched}: apt-get install grpc-proto")


def _tool(name: str, package: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise RuntimeError(f"{name} not found on PATH: apt-get install {package}")
    return path


def _version_key() -> str:
    digest = hashlib.sha256()
    digest.update((PROTO_ROOT / PROTO_FILE).read_bytes())
    digest.update((_health_root() / HEALTH_FILE).read_bytes())
    digest.update(google.protobuf.__version__.encode())
    return digest.hexdigest()[:16]


def _run_protoc(out: Path) -> None:
    protoc = _tool("protoc", "protobuf-compiler")
    plugin = _tool("grpc_python_plugin", "protobuf-compiler-grpc")
    includes = [f"--proto_path={PROTO_ROOT}"]
    if PROTOBUF_INCLUDE.is_dir():
        includes.append(f"--proto_path={PROTOBUF_INCLUDE}")
    commands = [
        [protoc, *includes, f"--python_out={out}", f"--grpc_python_out={out}",
         f"--plugin=protoc-gen-grpc_python={plugin}", PROTO_FILE],
        # Messages only: the client calls Health/Check on the channel itself (load()).
        [protoc, f"--proto_path={_health_root()}", f"--python_out={out}", HEALTH_FILE],
    ]
    for command in commands:
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} failed ({result.returncode}): {result.stderr.strip()}")


def generate() -> Path:
    """The folder holding this version's generated modules, generating them first when there are none."""
    target = stubs_root() / _version_key()
    if target.is_dir():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=".generating-", dir=target.parent))
    try:
        _run_protoc(scratch)
        try:
            scratch.rename(target)
        except OSError:
            if not target.is_dir():
                raise
            # Another process renamed its identical copy into place first.
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return target


def load() -> Stubs:
    """Imports the generated modules (generating them when needed)."""
    folder = generate()
    # protoc names the modules after the proto package, motionprior.v1, and the service module imports
    # "motionprior.v1.motion_prior_pb2": adding the generated motionprior/ to this package's search path makes
    # motionprior.v1 a subpackage of this one, under exactly that name.
    package = sys.modules[__package__]
    generated = str(folder / "motionprior")
    if generated not in package.__path__:
        package.__path__.append(generated)
    from motionprior.v1 import motion_prior_pb2, motion_prior_pb2_grpc

    # health_pb2 belongs to the package grpc.health.v1, which would live inside grpcio's own grpc package (Debian
    # has no grpcio-health-checking): load the file under a private name instead. It imports nothing of its own.
    name = f"{__package__}._health_pb2"
    health = sys.modules.get(name)
    if health is None:
        spec = importlib.util.spec_from_file_location(name, folder / "grpc" / "health" / "v1" / "health_pb2.py")
        health = importlib.util.module_from_spec(spec)
        sys.modules[name] = health
        spec.loader.exec_module(health)
    return Stubs(motion_prior_pb2, motion_prior_pb2_grpc, health)
