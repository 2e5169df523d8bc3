"""A real motionprior-server for the tests: the binary of the build (MOTIONPRIOR_SERVER, default
build/release/server/motionprior-server) serving the shipped models on an ephemeral loopback port, one per session.
Tests skip where the binary or Debian's Python packages are missing, and nowhere else."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO_ROOT = Path(os.environ.get("MOTIONPRIOR_REPO", Path(__file__).resolve().parents[3]))
SERVER_BINARY = Path(os.environ.get("MOTIONPRIOR_SERVER", REPO_ROOT / "build/release/server/motionprior-server"))
MODELS = REPO_ROOT / "models"
# The machine is shared with training runs and compilers: generous bounds for start-up, none of them on the hot path.
START_TIMEOUT_S = 120.0
STOP_TIMEOUT_S = 15.0


@dataclass
class Server:
    process: subprocess.Popen
    target: str  # 127.0.0.1:<port>
    log: Path

    def log_tail(self, lines: int = 30) -> str:
        return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])


def _wait_for_port(process: subprocess.Popen, log: Path, deadline: float) -> int:
    # The server binds port 0 to a free port and logs it: "listening on port 41234 (plaintext; ...)".
    while time.monotonic() < deadline:
        found = re.search(r"listening on port (\d+)", log.read_text(errors="replace"))
        if found:
            return int(found.group(1))
        if process.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f"motionprior-server did not report its port (exit {process.poll()}):\n{log.read_text()}")


def _wait_until_serving(server: Server, deadline: float) -> None:
    from motionprior import Client, HealthStatus, MotionPriorError

    # Health is NOT_SERVING while the model loads (RPCs then answer UNAVAILABLE): wait for SERVING.
    with Client(server.target) as client:
        while time.monotonic() < deadline:
            if server.process.poll() is not None:
                break
            try:
                if client.health(timeout_s=5) == HealthStatus.SERVING:
                    return
            except MotionPriorError:
                pass
            time.sleep(0.1)
    raise RuntimeError(f"motionprior-server not SERVING (exit {server.process.poll()}):\n{server.log_tail()}")


def start_server(workdir: Path, extra_args: Sequence[str] = (), wait_until_serving: bool = True) -> Server:
    """Starts the server in workdir (its job store and log go there) and returns it once it listens, and by
    default once it is SERVING (over plaintext)."""
    if not SERVER_BINARY.is_file():
        pytest.skip(f"{SERVER_BINARY} is not built (cmake --build --preset release; or set MOTIONPRIOR_SERVER)")
    log = workdir / "server.log"
    args = [str(SERVER_BINARY), "--address", "127.0.0.1:0",
            "--checkpoint", str(MODELS / "prior.ckpt"), "--body-model", str(MODELS / "open_body.npz"),
            "--sequence-prior", str(MODELS / "sequence_prior.ckpt"),
            "--init-encoder", str(MODELS / "completion_encoder.ckpt"),
            "--job-store", str(workdir / "jobs.sqlite"),
            # One request and one job at a time, one thread each: the machine is shared.
            "--workers", "1", "--torch-threads", "1", "--completion-workers", "1", "--completion-torch-threads", "1",
            *extra_args]
    with log.open("w") as out:
        process = subprocess.Popen(args, cwd=workdir, stdout=out, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + START_TIMEOUT_S
    try:
        server = Server(process, f"127.0.0.1:{_wait_for_port(process, log, deadline)}", log)
        if wait_until_serving:
            _wait_until_serving(server, deadline)
    except BaseException:
        stop_server(process)
        raise
    return server


def stop_server(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)  # drains calls and jobs for --shutdown-grace-s, then exits 0
        try:
            process.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = start_server(tmp_path_factory.mktemp("server"))
    yield running
    stop_server(running.process)
    assert running.process.returncode == 0, f"server exit {running.process.returncode}:\n{running.log_tail()}"


@pytest.fixture(scope="session")
def client(server: Server):
    from motionprior import Client

    with Client(server.target, timeout_s=60) as connected:
        yield connected
