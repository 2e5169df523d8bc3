"""Conversions between the wrapper's types (types.py) and the generated messages (the Python side of
client/wire.cc). Enum values of the wrapper are the proto's numbers, so enums convert by value."""

from __future__ import annotations

from collections.abc import Sequence

import grpc
import numpy as np
import numpy.typing as npt

from motionprior import types as t
from motionprior.stubs import load

pb = load().pb2

_STATUS_CODES = {code.value[0]: code for code in grpc.StatusCode}


def status_code(number: int) -> grpc.StatusCode:
    return _STATUS_CODES.get(number, grpc.StatusCode.UNKNOWN)


def float_array(values: npt.ArrayLike) -> pb.FloatArray:
    array = np.asarray(values, dtype=np.float32)
    return pb.FloatArray(shape=array.shape, values=array.ravel().tolist())


def to_numpy(message: pb.FloatArray) -> np.ndarray | None:
    """None for an absent array (no shape): an output that was not asked for."""
    if not message.shape:
        return None
    return np.array(message.values, dtype=np.float32).reshape(tuple(message.shape))


def motion_to_proto(motion: t.Motion) -> pb.PoseSequence:
    return pb.PoseSequence(rotation_format=motion.rotation_format.value, rotations=float_array(motion.rotations),
                           translation_m=float_array(motion.translation_m),
                           timestamps_s=motion.timestamps_s.tolist(), betas=motion.betas.tolist(), fps=motion.fps,
                           name=motion.name)


def motion_from_proto(message: pb.PoseSequence) -> t.Motion:
    return t.Motion(rotations=to_numpy(message.rotations), translation_m=to_numpy(message.translation_m),
                    timestamps_s=np.array(message.timestamps_s, dtype=np.float64),
                    betas=np.array(message.betas, dtype=np.float32), fps=message.fps, name=message.name)


def latents_to_proto(latents: t.Latents) -> pb.Latents:
    message = pb.Latents(z=float_array(latents.z), betas=np.asarray(latents.betas, np.float32).tolist(),
                         duration_s=latents.duration_s, start_time_s=latents.start_time_s,
                         origin_m=np.asarray(latents.origin_m, np.float32).tolist(),
                         model_version=latents.model_version, heading_rad=latents.heading_rad)
    # Decode ignores mu and sigma: they travel only when present, as in the C++ client.
    if latents.mu is not None:
        message.mu.CopyFrom(float_array(latents.mu))
    if latents.sigma is not None:
        message.sigma.CopyFrom(float_array(latents.sigma))
    return message


def latents_from_proto(message: pb.Latents) -> t.Latents:
    return t.Latents(z=to_numpy(message.z), betas=np.array(message.betas, dtype=np.float32),
                     duration_s=message.duration_s, start_time_s=message.start_time_s,
                     origin_m=np.array(message.origin_m, dtype=np.float32), heading_rad=message.heading_rad,
                     model_version=message.model_version, mu=to_numpy(message.mu), sigma=to_numpy(message.sigma))


def outputs_to_proto(outputs: t.DecodeOutputs) -> pb.DecodeOutputs:
    return pb.DecodeOutputs(rotation_format=outputs.rotation_format.value, joints=outputs.joints,
                            vertices=outputs.vertices, bvh=outputs.bvh)


def decoded_from_proto(message: pb.DecodedMotion, outputs: t.DecodeOutputs) -> t.DecodedMotion:
    return t.DecodedMotion(motion=motion_from_proto(message.motion), joints_m=to_numpy(message.joints_m),
                           vertices_m=to_numpy(message.vertices_m), bvh=message.bvh if outputs.bvh else None)


def report_from_proto(message: pb.EncodeReport) -> t.EncodeReport:
    return t.EncodeReport(message.refine_iterations, message.stop_reason, message.mpjpe_before_mm,
                          message.mpjpe_after_mm, message.loss_before, message.loss_after,
                          message.refine_milliseconds)


def model_info_from_proto(message: pb.ModelInfo) -> t.ModelInfo:
    b, l, s = message.body_model, message.limits, message.sequence_prior
    return t.ModelInfo(
        model_version=message.model_version, num_primitives=message.num_primitives,
        latent_dim=message.latent_dim, num_betas=message.num_betas,
        pose_joint_names=list(message.pose_joint_names), output_joint_names=list(message.output_joint_names),
        body_model=t.BodyModelInfo(b.name, b.fingerprint, b.num_vertices, b.num_joints, b.num_betas),
        limits=t.Limits(l.max_frames, l.max_timestamps, l.max_vertices, l.max_message_bytes, l.max_sample_count,
                        l.max_duration_s, l.max_refine_iterations, l.max_refine_milliseconds),
        training_step=message.training_step, validation_mpjpe_mm=message.validation_mpjpe_mm, notes=message.notes,
        server_version=message.server_version, default_refine_iterations=message.default_refine_iterations,
        sequence_prior=(t.SequencePriorInfo(s.version, s.prior_model_version, s.training_step, s.validation_nll)
                        if message.HasField("sequence_prior") else None))


def frames_to_proto(clouds: Sequence[npt.ArrayLike], timestamps_s: Sequence[float]) -> list[pb.PointCloudFrame]:
    if len(clouds) != len(timestamps_s):
        raise ValueError(f"clouds: {len(clouds)} frames but {len(timestamps_s)} timestamps")
    return [pb.PointCloudFrame(timestamp_s=float(time), points_m=float_array(points))
            for points, time in zip(clouds, timestamps_s)]


def completion_options_to_proto(options: t.CompletionOptions) -> pb.CompletionOptions:
    message = pb.CompletionOptions(max_iterations=options.max_iterations, learning_rate=options.learning_rate,
                                   patience=options.patience, starts=options.starts,
                                   finalists=options.finalists)
    # proto3 optional fields: unset (None) is the server's default, distinct from an explicit 0 / false.
    for name in ("prior_weight", "function_tolerance", "optimize_betas", "chamfer_vertices", "per_frame_start",
                 "repair_passes"):
        value = getattr(options, name)
        if value is not None:
            setattr(message, name, value)
    return message


def job_from_proto(message: pb.Job) -> t.Job:
    p, s = message.progress, message.summary
    return t.Job(
        job_id=message.job_id, state=t.JobState(message.state), name=message.name, request_id=message.request_id,
        create_time_s=message.create_time_s, start_time_s=message.start_time_s, end_time_s=message.end_time_s,
        num_frames=message.num_frames, num_points=message.num_points, duration_s=message.duration_s,
        progress=t.JobProgress(p.fraction, p.stage, p.iteration, p.max_iterations, p.loss, p.chamfer_mm,
                               p.elapsed_s, p.eta_s),
        cancel_requested=message.cancel_requested, attempts=message.attempts,
        error=(t.JobError(status_code(message.error_code), message.error_message) if message.error_code else None),
        summary=t.CompletionSummary(s.termination, s.iterations, s.initial_chamfer_mm, s.final_chamfer_mm,
                                    s.init_s, s.run_s, s.used_init_encoder, s.best_iteration, s.starts_tried,
                                    s.repairs_tried, s.repairs_kept),
        latents=latents_from_proto(message.latents) if message.HasField("latents") else None,
        queue_wait_s=message.queue_wait_s, expire_time_s=message.expire_time_s, owner=message.owner)


def completion_info_from_proto(message: pb.CompletionInfo) -> t.CompletionInfo:
    l = message.limits
    return t.CompletionInfo(
        limits=t.CompletionLimits(l.max_frames, l.max_points_per_frame, l.max_total_points, l.max_duration_s,
                                  l.max_iterations),
        queue_capacity=message.queue_capacity, workers=message.workers, torch_threads=message.torch_threads,
        queued=message.queued, running=message.running, init_encoder=message.init_encoder,
        retention_s=message.retention_s, default_iterations=message.default_iterations,
        default_per_frame_start=message.default_per_frame_start,
        default_repair_passes=message.default_repair_passes)
