"""Encode, Decode and Sample against the real server and the shipped prior."""

import pytest

pytest.importorskip("motionprior")  # skips, saying which Debian package is missing
import grpc  # noqa: E402
import numpy as np  # noqa: E402
from motionprior import (DecodeOutputs, Latents, Motion, MotionPriorError, Refinement, RotationFormat,  # noqa: E402
                         SamplePrior)


def mpjpe_m(a: np.ndarray, b: np.ndarray) -> float:
    """Mean per-joint position error of two [T, J, 3] arrays, metres."""
    return float(np.linalg.norm(a - b, axis=-1).mean())


def rotation_matrices(axis_angle: np.ndarray) -> np.ndarray:
    """Rodrigues: [..., 3] rotation vectors -> [..., 3, 3]."""
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)[..., None]
    axis = axis_angle / np.maximum(np.linalg.norm(axis_angle, axis=-1, keepdims=True), 1e-12)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(axis.shape[:-1] + (3, 3))
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


@pytest.fixture(scope="module")
def sampled(client):
    """A 2 s motion from the learned prior at 30 fps, with its joints: a realistic motion to encode."""
    result = client.sample(count=1, duration_s=2.0, seed=11, decode_fps=30, outputs=DecodeOutputs(joints=True))
    return result.decoded[0]


def test_model_info(client):
    info = client.model_info()
    assert info.model_version.startswith("mp-prior-")
    assert (info.num_primitives, info.latent_dim) == (8, 256)
    assert len(info.pose_joint_names) == 20 and info.pose_joint_names[0] == "pelvis"
    assert info.pose_joint_names[-1] == "right_wrist"
    assert len(info.output_joint_names) == 22
    assert info.body_model.num_joints == 24 and info.body_model.num_vertices > 0
    assert info.limits.max_frames > 0 and info.limits.max_timestamps > 0
    assert info.sequence_prior is not None and info.sequence_prior.prior_model_version == info.model_version


def test_encode_decode_round_trip_reconstructs_the_motion(client, sampled):
    motion = sampled.motion
    result = client.encode_with_report(motion, refinement=Refinement(max_iterations=25))
    latents = result.latents
    assert latents.z.shape == (8, 256) and latents.mu.shape == (8, 256) and latents.sigma.shape == (8, 256)
    assert latents.duration_s == pytest.approx(2.0, abs=1e-6)
    assert result.report.refine_iterations == 25
    assert result.report.mpjpe_after_mm < result.report.mpjpe_before_mm

    decoded = client.decode(latents, motion.timestamps_s, outputs=DecodeOutputs(joints=True))
    assert decoded.motion.rotations.shape == (61, 20, 6)
    assert decoded.joints_m.shape == (61, 22, 3)
    np.testing.assert_array_equal(decoded.motion.timestamps_s, motion.timestamps_s)
    error = mpjpe_m(decoded.joints_m, sampled.joints_m)
    # Against another motion of the prior the same joints are far apart: the reconstruction is of this one.
    other = client.sample(count=1, duration_s=2.0, seed=12, decode_fps=30, outputs=DecodeOutputs(joints=True))
    unrelated = mpjpe_m(other.decoded[0].joints_m, sampled.joints_m)
    assert error < 0.04, f"round-trip MPJPE {error * 1000:.1f} mm"  # 17 mm measured
    assert error < 0.25 * unrelated, f"{error * 1000:.1f} mm vs {unrelated * 1000:.1f} mm for another motion"
    root_error = np.linalg.norm(decoded.motion.translation_m - motion.translation_m, axis=-1).mean()
    assert root_error < 0.04, f"root {root_error * 1000:.1f} mm"  # 13 mm measured


def test_encode_at_fps_in_axis_angle(client, sampled):
    # The same motion as axis-angle at a nominal rate: the format follows from the array's shape.
    six_d = sampled.motion.rotations
    first, second = six_d[..., :3], six_d[..., 3:]
    matrices = np.stack([first, second, np.cross(first, second)], axis=-1)
    angle = np.arccos(np.clip((np.trace(matrices, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
    axis = np.stack([matrices[..., 2, 1] - matrices[..., 1, 2], matrices[..., 0, 2] - matrices[..., 2, 0],
                     matrices[..., 1, 0] - matrices[..., 0, 1]], axis=-1)
    axis_angle = axis / np.maximum(2 * np.sin(angle)[..., None], 1e-9) * angle[..., None]
    np.testing.assert_allclose(rotation_matrices(axis_angle), matrices, atol=2e-3)  # the conversion itself
    motion = Motion.at_fps(axis_angle, sampled.motion.translation_m, fps=30)
    assert motion.rotation_format == RotationFormat.AXIS_ANGLE
    latents = client.encode(motion, refinement=Refinement(max_iterations=0))
    decoded = client.decode(latents, fps=30, outputs=DecodeOutputs(joints=True))
    assert decoded.joints_m.shape == (61, 22, 3)
    assert mpjpe_m(decoded.joints_m, sampled.joints_m) < 0.06  # the encoder alone: 25 mm measured


def test_decode_at_explicit_timestamps(client, sampled):
    latents = client.encode(sampled.motion, refinement=Refinement(max_iterations=0))
    times = [0.0, 0.1, 0.37, 1.5, 2.5]  # irregular, the last one beyond the motion's 2 s
    six_d = client.decode(latents, times)
    assert six_d.motion.rotations.shape == (5, 20, 6) and six_d.motion.translation_m.shape == (5, 3)
    assert six_d.joints_m is None and six_d.vertices_m is None and six_d.bvh is None  # not asked for
    np.testing.assert_array_equal(six_d.motion.timestamps_s, times)  # echoed exactly

    at_fps = client.decode(latents, fps=10)  # 0, 0.1, ... 2.0: 21 frames
    np.testing.assert_allclose(at_fps.motion.timestamps_s, np.arange(21) / 10, atol=1e-9)
    np.testing.assert_allclose(at_fps.motion.rotations[:2], six_d.motion.rotations[:2], atol=1e-5)

    matrices = client.decode(latents, times, outputs=DecodeOutputs(rotation_format=RotationFormat.MATRIX))
    r = matrices.motion.rotations
    assert r.shape == (5, 20, 3, 3)
    np.testing.assert_allclose(r.swapaxes(-1, -2) @ r, np.broadcast_to(np.eye(3), r.shape), atol=1e-4)
    np.testing.assert_allclose(r[..., :, :2].swapaxes(-1, -2).reshape(5, 20, 6), six_d.motion.rotations, atol=1e-4)
    axis_angle = client.decode(latents, times, outputs=DecodeOutputs(rotation_format=RotationFormat.AXIS_ANGLE))
    np.testing.assert_allclose(rotation_matrices(axis_angle.motion.rotations), r, atol=1e-4)


def test_decode_returns_a_bvh_on_request(client, sampled):
    latents = client.encode(sampled.motion, refinement=Refinement(max_iterations=0))
    decoded = client.decode(latents, fps=30, outputs=DecodeOutputs(bvh=True))
    assert decoded.bvh.startswith("HIERARCHY")
    assert "Frames: 61" in decoded.bvh


def test_sample_with_a_seed_is_deterministic(client):
    first = client.sample(count=2, duration_s=1.5, seed=7)
    again = client.sample(count=2, duration_s=1.5, seed=7)
    other = client.sample(count=2, duration_s=1.5, seed=8)
    assert first.prior == SamplePrior.LEARNED and first.sequence_prior_version
    assert [l.z.shape for l in first.latents] == [(8, 256), (8, 256)]
    for a, b in zip(first.latents, again.latents):
        np.testing.assert_array_equal(a.z, b.z)  # bit for bit
    assert not np.array_equal(first.latents[0].z, first.latents[1].z)
    assert not np.array_equal(first.latents[0].z, other.latents[0].z)
    assert first.decoded == []  # decode_fps 0: latents only


def test_sample_from_the_gaussian_prior_keeps_given_primitives(client):
    given = np.full((3, 256), 0.5, dtype=np.float32)
    result = client.sample(count=1, duration_s=2.0, seed=3, prior=SamplePrior.GAUSSIAN, given_z=given)
    assert result.prior == SamplePrior.GAUSSIAN and result.sequence_prior_version == ""
    np.testing.assert_array_equal(result.latents[0].z[:3], given)


def test_a_bad_argument_raises_invalid_argument_naming_the_field(client, sampled):
    latents = client.encode(sampled.motion, refinement=Refinement(max_iterations=0))
    with pytest.raises(MotionPriorError) as unsorted:
        client.decode(latents, [0.0, 0.2, 0.1])
    assert unsorted.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert unsorted.value.message.startswith("timestamps_s[2]: must be sorted"), unsorted.value.message
    assert unsorted.value.method == "Decode"

    short = Motion(sampled.motion.rotations, sampled.motion.translation_m[:-1], sampled.motion.timestamps_s)
    with pytest.raises(MotionPriorError) as mismatched:
        client.encode(short)
    assert mismatched.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert mismatched.value.message.startswith("motion.translation_m"), mismatched.value.message

    foreign = Latents(z=latents.z, betas=latents.betas, duration_s=latents.duration_s, model_version="not-this-model")
    with pytest.raises(MotionPriorError) as wrong_model:
        client.decode(foreign, fps=10)
    assert wrong_model.value.code == grpc.StatusCode.FAILED_PRECONDITION


def test_arguments_the_client_can_check_itself_raise_value_error(client, sampled):
    latents = client.encode(sampled.motion, refinement=Refinement(max_iterations=0))
    with pytest.raises(ValueError, match="timestamps_s or fps"):
        client.decode(latents, [0.0], fps=30)
    with pytest.raises(ValueError, match="none of"):
        Motion(np.zeros((4, 20, 4)), np.zeros((4, 3)), np.arange(4) / 30)
