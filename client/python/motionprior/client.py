"""Client: a typed wrapper of motionprior.v1.MotionPrior and MotionCompletion with numpy arrays in and out (the
Python side of client/motionprior_client.h, with its semantics).

    with Client("127.0.0.1:50051") as client:
        latents = client.encode(Motion.at_fps(rotations, translation_m, fps=30))
        decoded = client.decode(latents, fps=60, outputs=DecodeOutputs(joints=True))
        decoded.joints_m                                  # [T, 22, 3] metres

Every call has a deadline (timeout_s of the call, else of the client) covering all its attempts, and is retried
with exponential backoff (+-20 % jitter) while the server answers UNAVAILABLE (starting up, loading the model,
restarting); any other failure raises MotionPriorError at once. Thread-safe: one client may be shared by threads.
"""

from __future__ import annotations

import random
import secrets
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TypeVar

import grpc
import numpy as np
import numpy.typing as npt

from motionprior import _wire as w
from motionprior import types as t
from motionprior.errors import MotionPriorError
from motionprior.stubs import load

_stubs = load()
pb, pb_grpc, health_pb2 = _stubs.pb2, _stubs.pb2_grpc, _stubs.health_pb2
R = TypeVar("R")


@dataclass(frozen=True)
class Tls:
    """TLS towards a server started with a certificate (docs/api.md, "TLS"). Paths to PEM files."""

    root_ca: str | Path | None = None  # the CA that signed the server's certificate; None: the system's roots
    cert_file: str | Path | None = None  # this client's certificate chain and key, for mutual TLS (both or neither)
    key_file: str | Path | None = None
    server_name: str | None = None  # check the certificate for this name instead of the target's host

    def credentials(self) -> grpc.ChannelCredentials:
        if (self.cert_file is None) != (self.key_file is None):
            raise ValueError("tls: cert_file and key_file go together (the client's certificate and key)")

        def read(path: str | Path | None, field: str) -> bytes | None:
            if path is None:
                return None
            try:
                return Path(path).read_bytes()
            except OSError as error:
                raise OSError(f"tls.{field}: {path}: {error.strerror}") from error

        return grpc.ssl_channel_credentials(root_certificates=read(self.root_ca, "root_ca"),
                                            private_key=read(self.key_file, "key_file"),
                                            certificate_chain=read(self.cert_file, "cert_file"))


class Client:
    """A channel to one motionprior-server (connected lazily: an unreachable server shows on the first call).

    target: gRPC target, "host:port" or e.g. "dns:///prior.example:50051".
    timeout_s: deadline of one call, all attempts included (a call's own timeout_s overrides it).
    max_attempts: attempts per call while the server answers UNAVAILABLE (>= 1).
    initial_backoff_s, backoff_multiplier, max_backoff_s: the pause before the second attempt, its growth per
        attempt and its cap.
    max_message_bytes: the largest message sent or received (match the server's limits.max_message_bytes).
    tls: None for plaintext (what the server speaks on loopback), else Tls(...).
    token: sent with every call as "authorization: Bearer <token>" metadata, for a server started with
        --token-file. Send it over TLS off loopback: plaintext metadata is readable on the network.

    Every call takes timeout_s (overriding the client's) and request_id (sent as "x-request-id" metadata: the id
    of the call's line in the server's log).
    """

    def __init__(self, target: str = "127.0.0.1:50051", *, timeout_s: float = 30.0, max_attempts: int = 5,
                 initial_backoff_s: float = 0.05, backoff_multiplier: float = 2.0, max_backoff_s: float = 2.0,
                 max_message_bytes: int = 64 << 20, tls: Tls | None = None, token: str | None = None) -> None:
        if not target:
            raise ValueError("target: must be host:port")
        if not timeout_s > 0:
            raise ValueError(f"timeout_s: must be > 0, got {timeout_s}")
        if max_attempts < 1:
            raise ValueError(f"max_attempts: must be >= 1, got {max_attempts}")
        if not (initial_backoff_s >= 0 and backoff_multiplier >= 1 and max_backoff_s >= initial_backoff_s):
            raise ValueError("backoff: need initial_backoff_s >= 0, backoff_multiplier >= 1, "
                             "max_backoff_s >= initial_backoff_s")
        if max_message_bytes < 1024:
            raise ValueError(f"max_message_bytes: must be >= 1024, got {max_message_bytes}")
        if token is not None and (not token or any(c in token for c in "\r\n")):
            raise ValueError("token: must be non-empty and on one line")
        self.target = target
        self._timeout_s = timeout_s
        self._max_attempts = max_attempts
        self._initial_backoff_s = initial_backoff_s
        self._backoff_multiplier = backoff_multiplier
        self._max_backoff_s = max_backoff_s
        self._token = token
        # Reconnect at the pace of our own retries: gRPC's default reconnect backoff (1 s growing to 120 s) would
        # make every retry fail fast while a server restarts.
        reconnect_ms = max(20, int(initial_backoff_s * 1000))
        options = [("grpc.max_send_message_length", max_message_bytes),
                   ("grpc.max_receive_message_length", max_message_bytes),
                   ("grpc.initial_reconnect_backoff_ms", reconnect_ms),
                   ("grpc.min_reconnect_backoff_ms", reconnect_ms),
                   ("grpc.max_reconnect_backoff_ms", max(reconnect_ms, int(max_backoff_s * 1000)))]
        if tls is None:
            self._channel = grpc.insecure_channel(target, options=options)
        else:
            if tls.server_name:
                options.append(("grpc.ssl_target_name_override", tls.server_name))
            self._channel = grpc.secure_channel(target, tls.credentials(), options=options)
        self._prior = pb_grpc.MotionPriorStub(self._channel)
        self._jobs = pb_grpc.MotionCompletionStub(self._channel)
        self._health_check = self._channel.unary_unary(
            "/grpc.health.v1.Health/Check", request_serializer=health_pb2.HealthCheckRequest.SerializeToString,
            response_deserializer=health_pb2.HealthCheckResponse.FromString)

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- motionprior.v1.MotionPrior ----

    def model_info(self, *, timeout_s: float | None = None, request_id: str = "") -> t.ModelInfo:
        request = pb.GetModelInfoRequest()
        response = self._call("GetModelInfo", partial(self._prior.GetModelInfo, request), timeout_s, request_id)
        return w.model_info_from_proto(response)

    def health(self, service: str = "", *, timeout_s: float | None = None) -> t.HealthStatus:
        """grpc.health.v1 Check: "" is the whole server, "motionprior.v1.MotionPrior" the prior,
        "motionprior.v1.MotionCompletion" the jobs. Not retried: it is the probe."""
        request = health_pb2.HealthCheckRequest(service=service)
        try:
            response = self._call("Health/Check", partial(self._health_check, request), timeout_s, "", retry=False)
        except MotionPriorError as error:
            if error.code == grpc.StatusCode.NOT_FOUND:
                return t.HealthStatus.SERVICE_UNKNOWN
            raise
        statuses = {health_pb2.HealthCheckResponse.SERVING: t.HealthStatus.SERVING,
                    health_pb2.HealthCheckResponse.NOT_SERVING: t.HealthStatus.NOT_SERVING,
                    health_pb2.HealthCheckResponse.SERVICE_UNKNOWN: t.HealthStatus.SERVICE_UNKNOWN}
        return statuses.get(response.status, t.HealthStatus.UNKNOWN)

    def encode(self, motion: t.Motion, *, refinement: t.Refinement | None = None, timeout_s: float | None = None,
               request_id: str = "") -> t.Latents:
        """The motion's latents; refinement None: the server's default (ModelInfo.default_refine_iterations)."""
        return self.encode_with_report(motion, refinement=refinement, timeout_s=timeout_s,
                                       request_id=request_id).latents

    def encode_with_report(self, motion: t.Motion, *, refinement: t.Refinement | None = None,
                           timeout_s: float | None = None, request_id: str = "") -> t.EncodeResult:
        """encode, and the report of what the refinement gained."""
        request = pb.EncodeRequest(motion=w.motion_to_proto(motion))
        if refinement is not None:
            request.refinement.max_iterations = refinement.max_iterations
            request.refinement.max_milliseconds = refinement.max_milliseconds
        response = self._call("Encode", partial(self._prior.Encode, request), timeout_s, request_id)
        return t.EncodeResult(w.latents_from_proto(response.latents), w.report_from_proto(response.report))

    def decode(self, latents: t.Latents, timestamps_s: npt.ArrayLike | None = None, *, fps: float | None = None,
               outputs: t.DecodeOutputs = t.DecodeOutputs(), timeout_s: float | None = None,
               request_id: str = "") -> t.DecodedMotion:
        """Poses at timestamps_s (seconds on the encoded motion's clock, non-decreasing, may extrapolate), or at
        fps over the latents' span: start_time_s + k / fps, k = 0 .. floor(duration_s * fps)."""
        request = pb.DecodeRequest(latents=w.latents_to_proto(latents), outputs=w.outputs_to_proto(outputs))
        _set_times(request, timestamps_s, fps)
        response = self._call("Decode", partial(self._prior.Decode, request), timeout_s, request_id)
        return w.decoded_from_proto(response.decoded, outputs)

    def sample(self, count: int = 1, duration_s: float = 4.0, seed: int = 0, *, temperature: float | None = None,
               decode_fps: float = 0.0, outputs: t.DecodeOutputs = t.DecodeOutputs(),
               prior: t.SamplePrior = t.SamplePrior.DEFAULT, betas: npt.ArrayLike = (),
               given_z: npt.ArrayLike | None = None, continue_from: t.Motion | None = None,
               continue_fit_iterations: int | None = None, ground: bool = True, timeout_s: float | None = None,
               request_id: str = "") -> t.SampleResult:
        """count motions of duration_s drawn from the prior (the same request and seed: the same latents, bit for
        bit), decoded at decode_fps when > 0. temperature None: 1. given_z [k, D]: the first k primitives, kept.
        continue_from: a motion to go on from, duration_s seconds more (docs/api.md, Sample). ground False: the
        draws are not stood on the training motions' floor (origin y stays 0)."""
        request = pb.SampleRequest(count=count, duration_s=duration_s, seed=seed, decode_fps=decode_fps,
                                   decode_outputs=w.outputs_to_proto(outputs), prior=prior.value,
                                   betas=np.asarray(betas, np.float32).tolist())
        if temperature is not None:
            request.temperature = temperature
        if given_z is not None:
            request.given_z.CopyFrom(w.float_array(given_z))
        if continue_from is not None:
            request.continue_from.CopyFrom(w.motion_to_proto(continue_from))
        if continue_fit_iterations is not None:
            request.continue_fit_iterations = continue_fit_iterations
        if not ground:
            request.ground = False
        response = self._call("Sample", partial(self._prior.Sample, request), timeout_s, request_id)
        return t.SampleResult(latents=[w.latents_from_proto(l) for l in response.latents],
                              decoded=[w.decoded_from_proto(d, outputs) for d in response.decoded],
                              prior=t.SamplePrior(response.prior),
                              sequence_prior_version=response.sequence_prior_version)

    # ---- motionprior.v1.MotionCompletion ----

    def complete(self, clouds: Sequence[npt.ArrayLike], timestamps_s: npt.ArrayLike | None = None, *,
                 fps: float | None = None, options: t.CompletionOptions = t.CompletionOptions(), name: str = "",
                 request_id: str = "", upload: t.UploadOptions = t.UploadOptions(),
                 timeout_s: float | None = None) -> t.Job:
        """Submits a completion job and returns it at once (QUEUED). clouds: one [P, 3] array of points (metres)
        per frame (P may differ between frames; an [F, P, 3] array is F frames), at timestamps_s (strictly
        increasing) or at k / fps. request_id is the job's idempotency key (empty: a new one): every attempt of
        this call sends the same one, so a retried submission never makes two jobs; it is also the call's
        x-request-id, the id of the server's log line. An input larger than
        upload.chunk_bytes travels as an UploadPointClouds stream."""
        if upload.chunk_frames < 1 or upload.chunk_bytes < 1:
            raise ValueError("upload: chunk_frames and chunk_bytes must be >= 1")
        frames = w.frames_to_proto(clouds, _frame_times(len(clouds), timestamps_s, fps))
        request_id = request_id or f"req-{secrets.token_hex(16)}"
        header = pb.CompleteRequest(options=w.completion_options_to_proto(options), name=name, request_id=request_id)
        if sum(_frame_bytes(f) for f in frames) <= upload.chunk_bytes:
            request = pb.CompleteRequest()
            request.CopyFrom(header)
            request.frames.extend(frames)
            return w.job_from_proto(self._call("Complete", partial(self._jobs.Complete, request), timeout_s,
                                               request_id))

        def upload_stream(**kwargs: object) -> pb.Job:
            # A fresh stream for every attempt.
            return self._jobs.UploadPointClouds(_upload_messages(header, frames, upload), **kwargs)

        return w.job_from_proto(self._call("UploadPointClouds", upload_stream, timeout_s, request_id))

    def get_job(self, job_id: str, *, timeout_s: float | None = None, request_id: str = "") -> t.Job:
        """The job now, with its latents once SUCCEEDED (NOT_FOUND for an unknown or expired job_id)."""
        request = pb.GetJobRequest(job_id=job_id)
        return w.job_from_proto(self._call("GetJob", partial(self._jobs.GetJob, request), timeout_s, request_id))

    def list_jobs(self, states: Sequence[t.JobState] = (), *, page_size: int = 0, page_token: str = "",
                  timeout_s: float | None = None, request_id: str = "") -> t.JobList:
        """Jobs newest first (without latents), only those in `states` when given; page_size 0: 50."""
        request = pb.ListJobsRequest(states=[s.value for s in states], page_size=page_size, page_token=page_token)
        response = self._call("ListJobs", partial(self._jobs.ListJobs, request), timeout_s, request_id)
        return t.JobList([w.job_from_proto(j) for j in response.jobs], response.next_page_token)

    def wait_job(self, job_id: str, *, timeout_s: float | None = None, request_id: str = "") -> t.Job:
        """The job once final (SUCCEEDED, FAILED or CANCELLED: check job.state); DEADLINE_EXCEEDED at the call's
        deadline while the job keeps running."""
        request = pb.WaitJobRequest(job_id=job_id)
        return w.job_from_proto(self._call("WaitJob", partial(self._jobs.WaitJob, request), timeout_s, request_id))

    def cancel_job(self, job_id: str, *, timeout_s: float | None = None, request_id: str = "") -> t.Job:
        """A queued job ends CANCELLED at once, a running one at its next iteration (wait_job sees it end)."""
        request = pb.CancelJobRequest(job_id=job_id)
        return w.job_from_proto(self._call("CancelJob", partial(self._jobs.CancelJob, request), timeout_s, request_id))

    def watch_job(self, job_id: str, *, max_updates_per_s: float = 0.0, timeout_s: float | None = None,
                  request_id: str = "") -> Iterator[t.Job]:
        """The job now, then on every change and at most max_updates_per_s times a second (0: the server's 10)
        while it runs, ending after its final state. Leaving the loop early cancels the watch. A retry after
        UNAVAILABLE starts a new watch, so an update may repeat."""
        request = pb.WatchJobRequest(job_id=job_id, max_updates_per_s=max_updates_per_s)
        deadline = self._deadline(timeout_s)
        attempt = 1
        while True:
            stream = self._jobs.WatchJob(request, timeout=self._remaining(deadline),
                                         metadata=self._metadata(request_id))
            try:
                for message in stream:
                    yield w.job_from_proto(message)
                return
            except grpc.RpcError as error:
                if not self._pause_before_retry(error, attempt, deadline):
                    raise MotionPriorError(error.code(), error.details() or "", "WatchJob") from None
            finally:
                stream.cancel()
            attempt += 1

    def job_result(self, job_id: str, timestamps_s: npt.ArrayLike | None = None, *, fps: float | None = None,
                   outputs: t.DecodeOutputs = t.DecodeOutputs(), timeout_s: float | None = None,
                   request_id: str = "") -> t.JobResult:
        """A succeeded job's latents, and its motion decoded at timestamps_s (the input's clock) or at fps over
        the input's span when either is given (FAILED_PRECONDITION for a job that did not succeed)."""
        request = pb.GetJobResultRequest(job_id=job_id, outputs=w.outputs_to_proto(outputs))
        if timestamps_s is not None or fps is not None:
            _set_times(request, timestamps_s, fps)
        response = self._call("GetJobResult", partial(self._jobs.GetJobResult, request), timeout_s, request_id)
        decoded = w.decoded_from_proto(response.decoded, outputs) if response.HasField("decoded") else None
        return t.JobResult(w.job_from_proto(response.job), w.latents_from_proto(response.latents), decoded)

    def completion_info(self, *, timeout_s: float | None = None, request_id: str = "") -> t.CompletionInfo:
        request = pb.GetCompletionInfoRequest()
        response = self._call("GetCompletionInfo", partial(self._jobs.GetCompletionInfo, request), timeout_s,
                              request_id)
        return w.completion_info_from_proto(response)

    # ---- calls ----

    def _metadata(self, request_id: str) -> list[tuple[str, str]]:
        metadata = []
        if request_id:
            metadata.append(("x-request-id", request_id))  # the server logs it as the call's id
        if self._token is not None:
            # Plain metadata rather than grpc.access_token_call_credentials: gRPC refuses call credentials on a
            # plaintext channel, and plaintext is what the server speaks on loopback.
            metadata.append(("authorization", f"Bearer {self._token}"))
        return metadata

    def _deadline(self, timeout_s: float | None) -> float:
        return time.monotonic() + (timeout_s if timeout_s is not None else self._timeout_s)

    @staticmethod
    def _remaining(deadline: float) -> float:
        return max(0.0, deadline - time.monotonic())

    def _pause_before_retry(self, error: grpc.RpcError, attempt: int, deadline: float) -> bool:
        """Sleeps the backoff before attempt + 1 and says True when `error` is worth another attempt."""
        if error.code() != grpc.StatusCode.UNAVAILABLE or attempt >= self._max_attempts:
            return False
        backoff = min(self._initial_backoff_s * self._backoff_multiplier ** (attempt - 1), self._max_backoff_s)
        pause = backoff * random.uniform(0.8, 1.2)
        if time.monotonic() + pause >= deadline:
            return False
        time.sleep(pause)
        return True

    def _call(self, method: str, rpc: Callable[..., R], timeout_s: float | None, request_id: str,
              retry: bool = True) -> R:
        """rpc(timeout=..., metadata=...) until it succeeds, fails with a code other than UNAVAILABLE, runs out of
        attempts or the deadline passes."""
        deadline = self._deadline(timeout_s)
        attempt = 1
        while True:
            try:
                return rpc(timeout=self._remaining(deadline), metadata=self._metadata(request_id))
            except grpc.RpcError as error:
                if not retry or not self._pause_before_retry(error, attempt, deadline):
                    raise MotionPriorError(error.code(), error.details() or "", method) from None
            attempt += 1


def _set_times(request: pb.DecodeRequest | pb.GetJobResultRequest, timestamps_s: npt.ArrayLike | None,
               fps: float | None) -> None:
    if (timestamps_s is None) == (fps is None):
        raise ValueError("give timestamps_s or fps (one of them)")
    if fps is not None:
        request.fps = fps
    else:
        request.timestamps_s.extend(np.asarray(timestamps_s, dtype=np.float64).ravel().tolist())


def _frame_times(frames: int, timestamps_s: npt.ArrayLike | None, fps: float | None) -> list[float]:
    if (timestamps_s is None) == (fps is None):
        raise ValueError("give timestamps_s or fps (one of them)")
    if fps is not None:
        if not fps > 0:
            raise ValueError(f"fps: must be > 0, got {fps}")
        return (np.arange(frames) / fps).tolist()
    return np.asarray(timestamps_s, dtype=np.float64).ravel().tolist()


def _frame_bytes(frame: pb.PointCloudFrame) -> int:
    # Near enough to cut chunks: 4 bytes a coordinate and the frame's own fields.
    return 4 * len(frame.points_m.values) + 32


def _upload_messages(header: pb.CompleteRequest, frames: Sequence[pb.PointCloudFrame],
                     upload: t.UploadOptions) -> Iterator[pb.UploadPointCloudsRequest]:
    """The UploadPointClouds stream: the request first, frames in chunks, the final message marked `last` (without
    the mark the server takes the stream for a truncated one and makes no job)."""
    message = pb.UploadPointCloudsRequest(request=header)
    size = 0
    for frame in frames:
        message.frames.append(frame)
        size += _frame_bytes(frame)
        if len(message.frames) >= upload.chunk_frames or size >= upload.chunk_bytes:
            yield message
            message, size = pb.UploadPointCloudsRequest(), 0
    message.last = True
    yield message
