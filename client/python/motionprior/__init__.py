"""Python client of the motionprior gRPC service (motionprior.v1): numpy in, numpy out.

    from motionprior import Client, DecodeOutputs
    with Client("127.0.0.1:50051") as client:
        sample = client.sample(count=1, duration_s=4, seed=7)
        motion = client.decode(sample.latents[0], fps=60, outputs=DecodeOutputs(joints=True))

The gRPC stubs are generated from proto/motionprior/v1/motion_prior.proto on first import (stubs.py).
"""

try:
    import grpc  # noqa: F401
    import google.protobuf  # noqa: F401
    import numpy  # noqa: F401
except ImportError as error:
    raise ImportError(f"motionprior needs Debian's python3-grpcio, python3-protobuf and python3-numpy (run with "
                      f"/usr/bin/python3): {error}") from error

from motionprior.client import Client, Tls
from motionprior.errors import MotionPriorError
from motionprior.types import (BodyModelInfo, CompletionInfo, CompletionLimits, CompletionOptions,
                               CompletionSummary, DecodedMotion, DecodeOutputs, EncodeReport, EncodeResult,
                               HealthStatus, Job, JobError, JobList, JobProgress, JobResult, JobState, Latents,
                               Limits, ModelInfo, Motion, Refinement, RotationFormat, SamplePrior, SampleResult,
                               SequencePriorInfo, UploadOptions, rotation_format_of)

__all__ = ["BodyModelInfo", "Client", "CompletionInfo", "CompletionLimits", "CompletionOptions", "CompletionSummary",
           "DecodedMotion", "DecodeOutputs", "EncodeReport", "EncodeResult", "HealthStatus", "Job", "JobError",
           "JobList", "JobProgress", "JobResult", "JobState", "Latents", "Limits", "ModelInfo", "Motion",
           "MotionPriorError", "Refinement", "RotationFormat", "SamplePrior", "SampleResult", "SequencePriorInfo",
           "Tls", "UploadOptions", "rotation_format_of"]
