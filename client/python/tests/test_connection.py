"""The client's connection semantics: retries of UNAVAILABLE with backoff, deadlines, the bearer token, TLS."""

import hashlib
import shutil
import socket
import subprocess
import time
from concurrent import futures

import pytest

pytest.importorskip("motionprior")  # skips, saying which Debian package is missing
import grpc  # noqa: E402
from conftest import SERVER_BINARY, start_server, stop_server  # noqa: E402
from motionprior import Client, CompletionOptions, MotionPriorError, Tls  # noqa: E402
from motionprior.stubs import load  # noqa: E402

pb, pb_grpc = load().pb2, load().pb2_grpc


class ScriptedPrior(pb_grpc.MotionPriorServicer):
    """GetModelInfo answering with the given codes first (then OK), recording each call's metadata. Not a
    stand-in for the service (the other tests use the real one): the only way to make a server answer
    UNAVAILABLE a known number of times."""

    def __init__(self, codes=()):
        self.codes = list(codes)
        self.metadata = []

    def GetModelInfo(self, request, context):
        self.metadata.append(dict(context.invocation_metadata()))
        if self.codes:
            context.abort(self.codes.pop(0), "scripted failure")
        return pb.ModelInfo(model_version="scripted")


@pytest.fixture
def scripted():
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=2))
    servicer = ScriptedPrior()
    pb_grpc.add_MotionPriorServicer_to_server(servicer, server)
    port = server.add_insecure_port("127.0.0.1:0")
    server.start()
    yield servicer, f"127.0.0.1:{port}"
    server.stop(grace=None)


def test_unavailable_is_retried_until_max_attempts(scripted):
    servicer, target = scripted
    servicer.codes = [grpc.StatusCode.UNAVAILABLE] * 2
    with Client(target, max_attempts=3, initial_backoff_s=0.05) as client:
        started = time.monotonic()
        assert client.model_info().model_version == "scripted"
        assert time.monotonic() - started >= 0.8 * (0.05 + 0.1)  # the two backoffs, less their jitter
    assert len(servicer.metadata) == 3

    servicer.codes, servicer.metadata = [grpc.StatusCode.UNAVAILABLE] * 2, []
    with Client(target, max_attempts=2) as client, pytest.raises(MotionPriorError) as failed:
        client.model_info()
    assert failed.value.code == grpc.StatusCode.UNAVAILABLE and failed.value.message == "scripted failure"
    assert len(servicer.metadata) == 2


def test_other_codes_are_not_retried(scripted):
    servicer, target = scripted
    servicer.codes = [grpc.StatusCode.RESOURCE_EXHAUSTED]
    with Client(target) as client, pytest.raises(MotionPriorError) as failed:
        client.model_info()
    assert failed.value.code == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert len(servicer.metadata) == 1


def test_the_deadline_covers_every_attempt():
    # A port nobody listens on (the kernel's choice, closed again): every attempt is UNAVAILABLE at once.
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with Client(f"127.0.0.1:{port}", timeout_s=0.5, max_attempts=1000, initial_backoff_s=0.05,
                max_backoff_s=0.1) as client:
        started = time.monotonic()
        with pytest.raises(MotionPriorError) as failed:
            client.model_info()
        elapsed = time.monotonic() - started
    assert failed.value.code == grpc.StatusCode.UNAVAILABLE
    assert 0.3 <= elapsed < 2.0, elapsed  # retried until the next pause would pass the deadline


def test_the_token_and_request_id_travel_as_metadata(scripted):
    servicer, target = scripted
    with Client(target, token="s3cret-token") as client:
        client.model_info(request_id="python-42")
    assert servicer.metadata[0]["authorization"] == "Bearer s3cret-token"
    assert servicer.metadata[0]["x-request-id"] == "python-42"
    with Client(target) as client:
        client.model_info()
    assert "authorization" not in servicer.metadata[1]
    with pytest.raises(ValueError, match="token"):
        Client(target, token="two\nlines")


@pytest.fixture(scope="module")
def certificates(tmp_path_factory):
    """A CA; a server certificate it signed for the name prior.test only (not 127.0.0.1, so reaching the server by
    address needs the name override); a client certificate it signed."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed (apt-get install openssl)")
    folder = tmp_path_factory.mktemp("tls")
    key = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    steps = [
        ["req", "-x509", *key, "-days", "2", "-subj", "/CN=test-ca", "-keyout", "ca.key", "-out", "ca.pem"],
        ["req", *key, "-subj", "/CN=prior.test", "-keyout", "server.key", "-out", "server.csr"],
        ["x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-days", "2",
         "-extfile", "server.ext", "-out", "server.pem"],
        ["req", *key, "-subj", "/CN=client", "-keyout", "client.key", "-out", "client.csr"],
        ["x509", "-req", "-in", "client.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-days", "2",
         "-out", "client.pem"],
    ]
    (folder / "server.ext").write_text("subjectAltName=DNS:prior.test\n")
    for step in steps:
        subprocess.run(["openssl", *step], cwd=folder, check=True, capture_output=True)
    return folder


def test_mutual_tls_with_a_server_name_override_while_the_model_loads(tmp_path, certificates):
    c = certificates
    server = start_server(tmp_path, ["--tls-cert", str(c / "server.pem"), "--tls-key", str(c / "server.key"),
                                     "--tls-client-ca", str(c / "ca.pem")], wait_until_serving=False)
    try:
        tls = Tls(root_ca=c / "ca.pem", cert_file=c / "client.pem", key_file=c / "client.key",
                  server_name="prior.test")
        # Called at once: while the model loads the server answers UNAVAILABLE, which the client retries.
        with Client(server.target, tls=tls, timeout_s=120, max_attempts=1000, max_backoff_s=0.5) as client:
            assert client.model_info().model_version.startswith("mp-prior-")

        refused = {
            "no client certificate": Tls(root_ca=c / "ca.pem", server_name="prior.test"),
            "the certificate's name not checked against the override": Tls(
                root_ca=c / "ca.pem", cert_file=c / "client.pem", key_file=c / "client.key"),
            "the system's roots": Tls(cert_file=c / "client.pem", key_file=c / "client.key",
                                      server_name="prior.test"),
        }
        for why, options in refused.items():
            with Client(server.target, tls=options, timeout_s=10, max_attempts=1) as client:
                with pytest.raises(MotionPriorError) as failed:
                    client.health()
                assert failed.value.code == grpc.StatusCode.UNAVAILABLE, why
        with Client(server.target, timeout_s=10, max_attempts=1) as plaintext, pytest.raises(MotionPriorError):
            plaintext.health()
    finally:
        stop_server(server.process)


def test_tls_files_are_checked_when_the_client_is_made(tmp_path, certificates):
    with pytest.raises(ValueError, match="go together"):
        Client("127.0.0.1:1", tls=Tls(cert_file=certificates / "client.pem"))
    with pytest.raises(OSError, match="tls.root_ca"):
        Client("127.0.0.1:1", tls=Tls(root_ca=tmp_path / "missing.pem"))


def test_bearer_tokens_against_a_server_with_a_token_file(tmp_path):
    if not SERVER_BINARY.is_file():
        pytest.skip(f"{SERVER_BINARY} is not built")
    tokens = {"reader-7f3a9c": "reader read", "submitter-51be02": "submitter read,submit"}
    # The server keeps SHA-256 digests only (server/token_auth.h).
    (tmp_path / "tokens").write_text("".join(f"sha256:{hashlib.sha256(token.encode()).hexdigest()} {who}\n"
                                             for token, who in tokens.items()))
    server = start_server(tmp_path, ["--token-file", str(tmp_path / "tokens")])  # health needs no token
    clouds, times = [[[0.0, 1.0, 0.0]], [[0.0, 1.1, 0.0]]], [0.0, 0.1]
    try:
        for token in (None, "not-a-listed-token"):
            with Client(server.target, token=token) as client, pytest.raises(MotionPriorError) as refused:
                client.model_info()
            assert refused.value.code == grpc.StatusCode.UNAUTHENTICATED, token
        with Client(server.target, token="reader-7f3a9c") as reader:
            assert reader.model_info().model_version.startswith("mp-prior-")
            with pytest.raises(MotionPriorError) as denied:
                reader.complete(clouds, times)
            assert denied.value.code == grpc.StatusCode.PERMISSION_DENIED
        with Client(server.target, token="submitter-51be02") as submitter:
            job = submitter.complete(clouds, times, options=CompletionOptions(max_iterations=1))
            assert job.owner == "submitter"
            assert submitter.wait_job(job.job_id, timeout_s=60).state.is_final
    finally:
        stop_server(server.process)
