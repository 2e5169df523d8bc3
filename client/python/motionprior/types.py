"""The wrapper's plain types: numpy arrays in dataclasses, no protobuf (the Python side of client/types.h and
client/jobs.h).

Shapes and units are those of proto/motionprior/v1/motion_prior.proto: the local rotations of the 20 modelled SMPL
joints (ModelInfo.pose_joint_names) as [T, 20, 6] (6D: the first two columns of R), [T, 20, 3] (axis-angle, radians)
or [T, 20, 3, 3] (matrices acting on column vectors), the root displacement [T, 3] and joint positions [T, 22, 3]
in metres, Y up, timestamps in seconds. Float arrays are float32 (what the wire carries), timestamps float64.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import grpc
import numpy as np
import numpy.typing as npt

NUM_POSE_JOINTS = 20


class RotationFormat(enum.Enum):
    # The values are the proto's RotationFormat numbers.
    SIX_D = 1
    AXIS_ANGLE = 2
    MATRIX = 3


def rotation_format_of(rotations: np.ndarray) -> RotationFormat:
    """The format a rotations array is in, told by its shape ([T, 20, 6], [T, 20, 3] or [T, 20, 3, 3])."""
    shape = rotations.shape
    if len(shape) == 3 and shape[1] == NUM_POSE_JOINTS and shape[2] in (6, 3):
        return RotationFormat.SIX_D if shape[2] == 6 else RotationFormat.AXIS_ANGLE
    if len(shape) == 4 and shape[1] == NUM_POSE_JOINTS and shape[2:] == (3, 3):
        return RotationFormat.MATRIX
    raise ValueError(f"rotations: shape {list(shape)} is none of [T, 20, 6], [T, 20, 3], [T, 20, 3, 3]")


def _floats(values: npt.ArrayLike) -> np.ndarray:
    return np.asarray(values, dtype=np.float32)


def _no_floats() -> np.ndarray:
    return np.zeros(0, dtype=np.float32)


# Arrays do not compare with ==, so none of the array-carrying dataclasses below generate __eq__.
@dataclass(frozen=True, eq=False)
class Motion:
    """A pose sequence (proto PoseSequence): T frames of rotations and root displacement at strictly increasing
    timestamps. The rotation format follows from the array's shape."""

    rotations: np.ndarray  # [T, 20, 6], [T, 20, 3] or [T, 20, 3, 3]
    translation_m: np.ndarray  # [T, 3]
    timestamps_s: np.ndarray  # [T]
    betas: np.ndarray = field(default_factory=_no_floats)  # [S] body shape
    fps: float = 0.0  # nominal rate, informational (0: irregular)
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotations", _floats(self.rotations))
        object.__setattr__(self, "translation_m", _floats(self.translation_m))
        object.__setattr__(self, "timestamps_s", np.asarray(self.timestamps_s, dtype=np.float64))
        object.__setattr__(self, "betas", _floats(self.betas))
        rotation_format_of(self.rotations)

    @classmethod
    def at_fps(cls, rotations: npt.ArrayLike, translation_m: npt.ArrayLike, fps: float, *,
               start_time_s: float = 0.0, betas: npt.ArrayLike = (), name: str = "") -> Motion:
        """Frames k = 0 .. T-1 at start_time_s + k / fps."""
        if not fps > 0:
            raise ValueError(f"fps: must be > 0, got {fps}")
        rotations = _floats(rotations)
        timestamps_s = start_time_s + np.arange(len(rotations)) / fps
        return cls(rotations, translation_m, timestamps_s, _floats(betas), fps, name)

    @property
    def rotation_format(self) -> RotationFormat:
        return rotation_format_of(self.rotations)

    @property
    def num_frames(self) -> int:
        return len(self.timestamps_s)


@dataclass(frozen=True, eq=False)
class Latents:
    """A motion's latent primitives and what Decode needs to place them in time and space (proto Latents).
    Edit betas (dataclasses.replace) to pose the motion on another body shape."""

    z: np.ndarray  # [m, D] the codes Decode uses
    betas: np.ndarray  # [S]
    duration_s: float
    start_time_s: float = 0.0  # the encoded motion's first timestamp
    origin_m: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=np.float32))  # (x0, 0, z0)
    heading_rad: float = 0.0  # the first frame's facing direction about +Y
    model_version: str = ""  # "" skips Decode's check that the latents are this server's model's
    mu: np.ndarray | None = None  # [m, D] Encode's posterior mean and standard deviation
    sigma: np.ndarray | None = None


@dataclass(frozen=True)
class Refinement:
    """Semi-amortized Encode (proto EncodeRefinement): Adam steps on the motion's reconstruction loss."""

    max_iterations: int = 0  # 0: the encoder's latents as they are
    max_milliseconds: float = 0.0  # 0: no budget beyond the call's deadline


@dataclass(frozen=True)
class EncodeReport:
    """What a refining Encode did and gained, on the frames it refined on."""

    refine_iterations: int
    stop_reason: str  # "no budget", "iterations" or "time"
    mpjpe_before_mm: float
    mpjpe_after_mm: float
    loss_before: float
    loss_after: float
    refine_milliseconds: float


@dataclass(frozen=True, eq=False)
class EncodeResult:
    latents: Latents  # z refined, mu the encoder's
    report: EncodeReport


@dataclass(frozen=True)
class DecodeOutputs:
    """What Decode returns besides the poses."""

    rotation_format: RotationFormat = RotationFormat.SIX_D
    joints: bool = False  # the 22 body joints [T, 22, 3]
    vertices: bool = False  # mesh vertices [T, V, 3] (V x 12 bytes per frame)
    bvh: bool = False  # a BVH file in the body model's 24-joint skeleton


@dataclass(frozen=True, eq=False)
class DecodedMotion:
    motion: Motion  # translation absolute, betas the latents'
    joints_m: np.ndarray | None = None  # [T, 22, 3] when asked for
    vertices_m: np.ndarray | None = None  # [T, V, 3] when asked for
    bvh: str | None = None  # when asked for


class SamplePrior(enum.Enum):
    # The values are the proto's SamplePrior numbers.
    DEFAULT = 0  # the server's learned sequence prior when it has one, else GAUSSIAN
    LEARNED = 1  # p(z_1 .. z_m | T, betas) learned from real motion
    GAUSSIAN = 2  # N(0, I) per primitive (the paper's)


@dataclass(frozen=True, eq=False)
class SampleResult:
    latents: list[Latents]
    decoded: list[DecodedMotion]  # empty unless decode_fps > 0
    prior: SamplePrior  # what was drawn from: LEARNED or GAUSSIAN
    sequence_prior_version: str  # "" for GAUSSIAN


@dataclass(frozen=True)
class Limits:
    max_frames: int
    max_timestamps: int
    max_vertices: int
    max_message_bytes: int
    max_sample_count: int
    max_duration_s: float
    max_refine_iterations: int
    max_refine_milliseconds: float


@dataclass(frozen=True)
class BodyModelInfo:
    name: str
    fingerprint: str
    num_vertices: int
    num_joints: int
    num_betas: int


@dataclass(frozen=True)
class SequencePriorInfo:
    version: str
    prior_model_version: str
    training_step: int
    validation_nll: float  # nats per latent dimension, held-out latents


@dataclass(frozen=True)
class ModelInfo:
    model_version: str
    num_primitives: int  # m
    latent_dim: int  # D
    num_betas: int  # S
    pose_joint_names: list[str]  # 20, the rotations' order
    output_joint_names: list[str]  # 22, the order of DecodedMotion.joints_m
    body_model: BodyModelInfo
    limits: Limits
    training_step: int
    validation_mpjpe_mm: float
    notes: str
    server_version: str
    default_refine_iterations: int  # Encode's refinement when a request names none
    sequence_prior: SequencePriorInfo | None  # None: Sample draws from N(0, I)


class HealthStatus(enum.Enum):
    UNKNOWN = 0
    SERVING = 1
    NOT_SERVING = 2
    SERVICE_UNKNOWN = 3


# ---- Completion jobs (motionprior.v1.MotionCompletion) ----

class JobState(enum.Enum):
    # The values are the proto's JobState numbers.
    UNSPECIFIED = 0
    QUEUED = 1
    RUNNING = 2
    SUCCEEDED = 3
    FAILED = 4
    CANCELLED = 5

    @property
    def is_final(self) -> bool:
        """SUCCEEDED, FAILED or CANCELLED: the job will not change any more."""
        return self in (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED)


@dataclass(frozen=True)
class CompletionOptions:
    """The optimizer's settings (proto CompletionOptions); zero or None: the server's default."""

    max_iterations: int = 0
    learning_rate: float = 0.0
    prior_weight: float | None = None
    function_tolerance: float | None = None
    patience: int = 0
    optimize_betas: bool | None = None
    starts: int = 0  # initial facings given a short fit first, 1 .. 8
    chamfer_vertices: int | None = None  # mesh vertices the Chamfer sees; 0: all
    # A rough per-frame fit of every cloud gets a full fit of its own too; None: the server's default (on).
    per_frame_start: bool | None = None
    finalists: int = 0  # facings' starts given a full fit each, 1 .. 8; 0: the default (1)
    # Segment repairs, 0 .. 3 (docs/completion.md, "Segment repair"); None: the server's default.
    repair_passes: int | None = None


@dataclass(frozen=True)
class UploadOptions:
    """An input larger than chunk_bytes travels as an UploadPointClouds stream of messages of at most chunk_frames
    frames or chunk_bytes bytes (as the C++ client does)."""

    chunk_frames: int = 16
    chunk_bytes: int = 4 << 20


@dataclass(frozen=True)
class JobProgress:
    fraction: float  # 0 .. 1
    stage: str  # queued, initializing, per-frame start: heading search|fit K/N, optimizing, finished
    iteration: int
    max_iterations: int
    loss: float
    chamfer_mm: float
    elapsed_s: float
    eta_s: float


@dataclass(frozen=True)
class CompletionSummary:
    termination: str  # "converged" or "max_iterations"
    iterations: int
    initial_chamfer_mm: float
    final_chamfer_mm: float
    init_s: float
    run_s: float
    used_init_encoder: bool
    best_iteration: int  # the iterate returned (0: the start)
    starts_tried: int
    repairs_tried: int = 0  # segment repairs run
    repairs_kept: int = 0  # of those, the ones that won


@dataclass(frozen=True)
class JobError:
    """Why a job FAILED or was CANCELLED."""

    code: grpc.StatusCode
    message: str


@dataclass(frozen=True, eq=False)
class Job:
    job_id: str
    state: JobState
    name: str
    request_id: str
    create_time_s: float  # seconds since the Unix epoch (0: not yet)
    start_time_s: float
    end_time_s: float
    num_frames: int
    num_points: int
    duration_s: float
    progress: JobProgress
    cancel_requested: bool
    attempts: int
    error: JobError | None
    summary: CompletionSummary
    latents: Latents | None  # SUCCEEDED, from get_job, wait_job and watch_job (not list_jobs)
    queue_wait_s: float
    expire_time_s: float  # when the server deletes the job (0: not finished)
    owner: str  # the principal whose token submitted it ("" when the server has no token file)


@dataclass(frozen=True, eq=False)
class JobList:
    jobs: list[Job]  # newest first
    next_page_token: str  # "" on the last page


@dataclass(frozen=True, eq=False)
class JobResult:
    job: Job
    latents: Latents
    decoded: DecodedMotion | None  # when timestamps or fps were given


@dataclass(frozen=True)
class CompletionLimits:
    max_frames: int
    max_points_per_frame: int
    max_total_points: int
    max_duration_s: float
    max_iterations: int


@dataclass(frozen=True)
class CompletionInfo:
    limits: CompletionLimits
    queue_capacity: int
    workers: int
    torch_threads: int
    queued: int
    running: int
    init_encoder: str  # "" when none is loaded
    retention_s: float
    default_iterations: int
    default_per_frame_start: bool
    default_repair_passes: int = 0
