"""Completion jobs from point clouds: submit, wait, result, list, cancel, streamed upload, errors."""

import pytest

pytest.importorskip("motionprior")  # skips, saying which Debian package is missing
import grpc  # noqa: E402
import numpy as np  # noqa: E402
from motionprior import CompletionOptions, DecodeOutputs, JobState, MotionPriorError, UploadOptions  # noqa: E402

FPS = 10
# Where the clouds are put: the completion has to find the body there, far from the origin the prior starts at.
OFFSET_M = np.array([1.5, 0.0, -2.0], dtype=np.float32)
# A small job, done in about a second: 30 iterations (the default is 200) on a 500-vertex subset of the mesh,
# from the facings' start alone (these tests check the jobs, not the fit).
SMALL = CompletionOptions(max_iterations=30, chamfer_vertices=500, per_frame_start=False)
# The same with the server's default start, which adds the per-frame start (a pose fit of every cloud) and keeps
# this 1 s motion facing the right way: from the facings alone it comes out backwards (214 mm MPJPE, mp-prior-3.1).
SMALL_PER_FRAME = CompletionOptions(max_iterations=30, chamfer_vertices=500)


@pytest.fixture(scope="module")
def truth(client):
    """A 1 s motion of the prior at 10 fps (11 frames): its joints, and 300 of its mesh vertices per frame."""
    sample = client.sample(count=1, duration_s=1.0, seed=5, decode_fps=FPS,
                           outputs=DecodeOutputs(joints=True, vertices=True)).decoded[0]
    rng = np.random.default_rng(0)
    clouds = [frame[rng.choice(len(frame), 300, replace=False)] + OFFSET_M for frame in sample.vertices_m]
    return sample.joints_m + OFFSET_M, np.stack(clouds), sample.motion.timestamps_s


def test_a_completion_job_is_submitted_waited_and_its_result_fetched(client, truth):
    joints, clouds, times = truth
    job = client.complete(clouds, times, options=SMALL_PER_FRAME, name="python-client-test")
    assert job.job_id.startswith("job-") and job.name == "python-client-test"
    assert (job.num_frames, job.num_points) == (11, 11 * 300)

    done = client.wait_job(job.job_id, timeout_s=90)
    assert done.state == JobState.SUCCEEDED, done.error
    assert done.state.is_final and done.error is None
    assert 1 <= done.summary.iterations <= SMALL_PER_FRAME.max_iterations
    assert done.summary.starts_tried == 5  # the default: four facings and the per-frame start
    assert done.latents is not None and done.latents.z.shape == (8, 256)

    result = client.job_result(job.job_id, fps=FPS, outputs=DecodeOutputs(joints=True))
    assert result.decoded.joints_m.shape == (11, 22, 3)
    np.testing.assert_allclose(result.decoded.motion.timestamps_s, times, atol=1e-6)
    # The completed body is the one in the clouds (87 mm measured with the per-frame start), not the prior's at the
    # origin 2.5 m away: its pelvis follows the clouds' (joint 0) and so do its joints.
    pelvis = np.linalg.norm(result.decoded.joints_m[:, 0] - joints[:, 0], axis=-1).mean()
    assert pelvis < 0.12, f"completion pelvis {pelvis * 1000:.0f} mm from the truth's"
    error = np.linalg.norm(result.decoded.joints_m - joints, axis=-1).mean()
    assert error < 0.12, f"completion MPJPE {error * 1000:.0f} mm"
    assert done.summary.final_chamfer_mm < done.summary.initial_chamfer_mm
    assert result.job.state == JobState.SUCCEEDED
    assert client.job_result(job.job_id).decoded is None  # neither timestamps nor fps: latents only

    listed = client.list_jobs([JobState.SUCCEEDED], page_size=1000)
    assert job.job_id in [j.job_id for j in listed.jobs]
    assert all(j.latents is None for j in listed.jobs)  # lists carry no latents
    assert client.cancel_job(job.job_id).state == JobState.SUCCEEDED  # a finished job is unchanged


def test_the_same_request_id_never_makes_a_second_job(client, truth):
    _, clouds, times = truth
    first = client.complete(clouds, times, options=SMALL, request_id="python-client-idempotent")
    again = client.complete(clouds, times, options=SMALL, request_id="python-client-idempotent")
    assert again.job_id == first.job_id
    client.cancel_job(first.job_id)


def test_a_large_input_is_uploaded_as_a_stream_and_a_job_can_be_cancelled(client, truth):
    _, clouds, _ = truth
    # 300 points are ~3.6 kB a frame: with 4 kB chunks the 11 frames take the UploadPointClouds stream.
    job = client.complete(clouds, fps=FPS, options=CompletionOptions(max_iterations=2000),
                          upload=UploadOptions(chunk_frames=4, chunk_bytes=4096))
    assert (job.num_frames, job.num_points) == (11, 11 * 300)
    assert job.duration_s == pytest.approx(1.0)
    client.cancel_job(job.job_id)
    ended = client.wait_job(job.job_id, timeout_s=30)
    assert ended.state == JobState.CANCELLED and ended.error is not None
    assert ended.error.code == grpc.StatusCode.CANCELLED
    with pytest.raises(MotionPriorError) as not_succeeded:
        client.job_result(job.job_id, fps=FPS)
    assert not_succeeded.value.code == grpc.StatusCode.FAILED_PRECONDITION


def test_watch_job_follows_a_job_to_its_end(client, truth):
    _, clouds, times = truth
    job = client.complete(clouds, times, options=SMALL)
    updates = list(client.watch_job(job.job_id, max_updates_per_s=20, timeout_s=90))
    assert updates[-1].state == JobState.SUCCEEDED
    assert all(not u.state.is_final for u in updates[:-1])
    iterations = [u.progress.iteration for u in updates]
    assert iterations == sorted(iterations)


def test_bad_clouds_and_unknown_jobs_are_refused(client, truth):
    _, clouds, times = truth
    with pytest.raises(MotionPriorError) as unsorted:
        client.complete(clouds[:3], [0.0, 0.2, 0.1])
    assert unsorted.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert unsorted.value.message.startswith("frames[2].timestamp_s"), unsorted.value.message
    with pytest.raises(MotionPriorError) as unknown:
        client.get_job("job-0000000000000000")
    assert unknown.value.code == grpc.StatusCode.NOT_FOUND


def test_completion_info(client):
    info = client.completion_info()
    assert info.workers == 1 and info.torch_threads == 1
    assert info.init_encoder.endswith("completion_encoder.ckpt")
    assert info.limits.max_frames > 0 and info.default_iterations > 0
    assert info.default_per_frame_start  # the service's default
    assert info.default_repair_passes == 1  # the service's default
