"""The paper's experiment: a human standing up and sitting down, or walking, seen by fixed cameras.

Tan, Kawabata & Ishikawa film a subject carrying 15 feature points with three
fixed, uncalibrated video cameras (640 x 480 pixels, 10 samples per second):
standing up from a chair and sitting down again (6.5 s, T = 65) and walking
(4.0 s, T = 40). This module builds that experiment procedurally, with known
ground truth, so that the factorization can be checked against it:

- :func:`human_motion` moves the skeleton of :mod:`mvfactor.simulation.body` (constant
  bone lengths in anthropometric proportions scaled to the subject's height) by
  forward kinematics of smooth joint-angle curves;
- :func:`~mvfactor.simulation.cameras.place_cameras` sets up cameras around the subject
  as in a lab;
- :func:`simulate` projects the motion into the cameras, adds pixel noise and drops
  detections, and returns :class:`~mvfactor.tracks.Tracks` with the truth.

Same arguments, same output, bit for bit: all randomness comes from
``np.random.default_rng`` seeded by ``seed``.

World frame (metres): Z up, X the subject's forward direction at the start, Y to
the subject's left (right-handed); the origin is on the floor below the pelvis at
the first frame. Cameras and images: see :mod:`mvfactor.simulation.cameras`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.simulation.body import (
    POINT_INDEX,
    POINT_NAMES,
    Body,
    Pose,
    forward_kinematics,
    minimum_jerk,
    rotation_x,
    rotation_y,
    rotation_z,
)
from mvfactor.simulation.cameras import CAMERA_MODELS, MAX_VIEWS, SimulatedCamera, place_cameras
from mvfactor.simulation.checks import (
    check_choice,
    check_count,
    check_finite,
    check_positive,
    check_seed,
)
from mvfactor.tracks import Tracks

__all__ = ["MOTIONS", "Simulation", "human_motion", "simulate"]

FloatArray = NDArray[np.float64]

#: The paper's two motions: name -> (duration in seconds, sampling rate in Hz).
MOTIONS: dict[str, tuple[float, float]] = {"sit-stand": (6.5, 10.0), "walk": (4.0, 10.0)}


def _bump(phase: FloatArray, centre: float, concentration: float) -> FloatArray:
    """Return a smooth periodic bump (von Mises), 1 at ``centre`` of the unit cycle."""
    return np.exp(concentration * (np.cos(2.0 * np.pi * (phase - centre)) - 1.0))


def _sit_stand(fraction: FloatArray, body: Body) -> FloatArray:
    """Sit, lean forward, stand up, stay, sit down, over ``fraction`` in [0, 1)."""
    tau = 6.5 * fraction  # the script below is written in seconds of the paper's 6.5 s
    lean = (
        minimum_jerk((tau - 0.6) / 1.0)
        - minimum_jerk((tau - 2.0) / 1.0)
        + minimum_jerk((tau - 3.8) / 0.8)
        - minimum_jerk((tau - 4.9) / 1.0)
    )
    rise = minimum_jerk((tau - 1.3) / 1.5) - minimum_jerk((tau - 4.1) / 1.6)
    deg = np.pi / 180.0
    knee_flexion = 90.0 * deg * (1.0 - rise)
    # Angles of the shank (ankle -> knee) and thigh (knee -> hip) from the vertical,
    # positive forwards: the shank tilts forward while rising, the thigh goes from
    # horizontal (seated) to vertical (standing).
    shank_angle = 12.0 * deg * np.sin(np.pi * rise)
    thigh_angle = shank_angle - knee_flexion
    trunk_angle = 45.0 * deg * lean
    # The feet stay on the floor, the hips above the origin while seated.
    up_shank = np.stack([np.sin(shank_angle), np.zeros_like(rise), np.cos(shank_angle)], -1)
    up_thigh = np.stack([np.sin(thigh_angle), np.zeros_like(rise), np.cos(thigh_angle)], -1)
    ankle_mid = np.array([body.thigh, 0.0, body.ankle_height])
    hip_mid = ankle_mid + body.shank * up_shank + body.thigh * up_thigh
    pelvis = hip_mid + np.array([0.0, 0.0, body.hip_drop])
    # Arms hang from the shoulders, forearms on the lap while seated; they swing
    # forward with the lean and slightly away from the body.
    arm_flexion = (5.0 + 5.0 * (1.0 - rise) + 30.0 * lean) * deg
    elbow_flexion = (10.0 + 60.0 * (1.0 - rise) * (1.0 - 0.5 * lean)) * deg
    abduction = np.full_like(rise, 6.0 * deg)
    upper = tuple(rotation_y(-arm_flexion) @ rotation_x(sign * abduction) for sign in (-1, 1))
    thigh = rotation_y(thigh_angle)
    shank = rotation_y(shank_angle)
    pose = Pose(
        pelvis=rotation_z(np.zeros_like(rise)),  # level, facing +X
        trunk=rotation_y(trunk_angle),
        head=rotation_y(0.5 * trunk_angle),
        upper_arm=(upper[0], upper[1]),
        forearm=(upper[0] @ rotation_y(-elbow_flexion), upper[1] @ rotation_y(-elbow_flexion)),
        thigh=(thigh, thigh),
        shank=(shank, shank),
    )
    return forward_kinematics(body, pelvis, pose)


def _walk(time: FloatArray, body: Body, height: float) -> FloatArray:
    """Walk along +X at a steady pace; ``time`` in seconds, right heel strike at 0."""
    froude = math.sqrt(height / 1.7)  # dynamic similarity: same gait, any stature
    speed = 1.3 * froude  # m/s
    cycle = 1.08 * froude  # s, one stride (two steps), not a multiple of 0.1 s
    deg = np.pi / 180.0
    phase = time / cycle
    turn = 2.0 * np.pi * phase
    stance_right = np.cos(turn - np.pi / 2.0)  # +1 at mid-stance of the right leg
    pelvis_yaw = 5.0 * deg * np.cos(turn)  # right hip forward at right heel strike
    pelvis_roll = -4.0 * deg * stance_right  # the swing side drops
    heading = rotation_z(pelvis_yaw)
    trunk = (
        rotation_z(pelvis_yaw - 8.0 * deg * np.cos(turn))  # shoulders counter-rotate
        @ rotation_y(np.full_like(turn, 4.0 * deg))
        @ rotation_x(2.0 * deg * stance_right)  # lean over the stance leg
    )
    thighs, shanks, uppers, forearms = [], [], [], []
    for sign, leg_phase in ((-1.0, phase), (1.0, phase + 0.5)):
        hip_flexion = (5.0 + 20.0 * np.cos(2.0 * np.pi * leg_phase)) * deg
        knee_flexion = (
            3.0 + 15.0 * _bump(leg_phase, 0.15, 15.0) + 57.0 * _bump(leg_phase, 0.72, 3.0)
        ) * deg
        hip_abduction = (2.0 + 3.0 * _bump(leg_phase, 0.72, 3.0)) * deg
        thigh = heading @ rotation_y(-hip_flexion) @ rotation_x(sign * hip_abduction)
        thighs.append(thigh)
        shanks.append(thigh @ rotation_y(knee_flexion))
        # The arm swings opposite to the leg of its own side.
        arm_flexion = (5.0 - 15.0 * np.cos(2.0 * np.pi * leg_phase)) * deg
        elbow_flexion = 15.0 * deg + 0.5 * (arm_flexion + 10.0 * deg)
        upper = trunk @ rotation_y(-arm_flexion) @ rotation_x(np.full_like(turn, sign * 8.0 * deg))
        uppers.append(upper)
        forearms.append(upper @ rotation_y(-elbow_flexion))
    pose = Pose(
        pelvis=heading @ rotation_x(pelvis_roll),
        trunk=trunk,
        head=trunk @ rotation_y(np.full_like(turn, -4.0 * deg)),
        upper_arm=(uppers[0], uppers[1]),
        forearm=(forearms[0], forearms[1]),
        thigh=(thighs[0], thighs[1]),
        shank=(shanks[0], shanks[1]),
    )
    sway = -0.02 * (height / 1.7) * stance_right  # the pelvis shifts over the stance foot
    pelvis = np.stack([speed * time, sway, np.zeros_like(time)], -1)
    points = forward_kinematics(body, pelvis, pose)
    # Lift the body so that the lower ankle is at its standing height: a smooth
    # minimum (within 4 mm) of the two ankles gives the vertical bob of the pelvis.
    ankles = points[:, [POINT_INDEX["right_ankle"], POINT_INDEX["left_ankle"]], 2]
    softness = 0.005
    lowest = -softness * np.logaddexp(-ankles[:, 0] / softness, -ankles[:, 1] / softness)
    points[..., 2] += (body.ankle_height - lowest)[:, None]
    return points


def human_motion(
    motion: str = "sit-stand",
    *,
    fps: float | None = None,
    duration: float | None = None,
    height: float = 1.7,
) -> FloatArray:
    """Return the 3-D trajectories of the 15 feature points during one of the paper's motions.

    The subject is a skeleton with constant bone lengths in standard
    anthropometric proportions, scaled to ``height``, moved by forward kinematics
    of smooth joint-angle curves:

    - ``"sit-stand"``: seated on a chair (hip joints 0.285 ``height`` above the
      floor, 0.48 m for 1.7 m; thighs horizontal, shanks vertical), the subject
      leans forward, stands up fully (about 1.5 s), stays upright for about 0.8 s
      and sits back down, with minimum-jerk transitions; the feet stay on the
      floor and the arms swing forward with the lean. The whole script is
      stretched over ``duration``.
    - ``"walk"``: a steady gait along +X at 1.3 m/s with a 1.08 s stride (both
      scaled by sqrt(height / 1.7)): hip flexion +25 / -15 deg, knee flexion
      peaking at 60 deg in swing, opposite arm swing, pelvic rotation, obliquity
      and sideways sway, and a vertical bob of the pelvis from keeping the lower
      ankle on the floor. The right heel strikes at time 0, the left half a stride
      later.

    Parameters
    ----------
    motion : {"sit-stand", "walk"}
        Which motion (see :data:`MOTIONS`).
    fps : float, optional
        Sampling rate in Hz; default from :data:`MOTIONS` (10 Hz).
    duration : float, optional
        Length of the recording in seconds; default from :data:`MOTIONS` (6.5 s
        and 4.0 s).
    height : float
        Stature of the subject in metres.

    Returns
    -------
    (n_frames, 15, 3) array
        Positions in metres of the points :data:`POINT_NAMES` at times
        ``arange(n_frames) / fps``, ``n_frames = round(duration * fps)``, in the
        world frame: Z up, X the subject's forward direction at the start, Y to
        the subject's left, origin on the floor below the pelvis at frame 0.

    Raises
    ------
    InputError
        For an unknown motion or a non-positive ``fps``, ``duration`` or
        ``height``.

    """
    n_frames, fps = _frame_count(motion, fps, duration)
    height = check_positive(height, "height")
    body = Body.of_height(height)
    time = np.arange(n_frames, dtype=np.float64) / fps
    if motion == "sit-stand":
        return _sit_stand(time / (n_frames / fps), body)
    return _walk(time, body, height)


@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated recording with its ground truth.

    Attributes
    ----------
    tracks : Tracks
        The 2-D tracks, ``xy`` of shape (n_views, n_frames, 15, 2) in pixels, NaN
        where dropped; confidence 1 where seen and NaN where dropped; views
        ``"cam1", "cam2", ...``, points :data:`POINT_NAMES`, frames
        ``0 .. n_frames - 1`` and ``fps``.
    points3d : (n_frames, 15, 3) array
        The true positions of the points in world metres (see :func:`human_motion`).
    cameras : tuple of SimulatedCamera, length n_views
        The cameras that made ``tracks``, in the order of its views.
    motion : str
        The motion's name, a key of :data:`MOTIONS`.

    """

    tracks: Tracks
    points3d: FloatArray
    cameras: tuple[SimulatedCamera, ...]
    motion: str


def simulate(
    motion: str = "sit-stand",
    *,
    n_views: int = 3,
    camera: str = "weak-perspective",
    noise_px: float = 0.0,
    dropout: float = 0.0,
    seed: int = 0,
    image_size: tuple[int, int] = (640, 480),
    fps: float | None = None,
    duration: float | None = None,
    height: float = 1.7,
) -> Simulation:
    """Simulate the paper's experiment: a human motion filmed by fixed cameras.

    The motion of :func:`human_motion` is projected into the cameras of
    :func:`place_cameras` (in front of a seated subject; along the left side of
    the walkway for walking, ``center_azimuth`` 90 deg), then Gaussian noise is
    added and detections are dropped. Same arguments give bit-identical output.

    Parameters
    ----------
    motion : {"sit-stand", "walk"}
        Which of the paper's motions.
    n_views : int
        Number of cameras, 2 to 64 (the paper used 3).
    camera : {"orthographic", "weak-perspective", "perspective"}
        The projection model of every camera.
    noise_px : float
        Standard deviation in pixels of the Gaussian noise added independently to
        x and y of every detection.
    dropout : float
        Fraction in [0, 1) of the detections (view, frame, point) removed, each
        independently: NaN in ``xy`` and in ``confidence``.
    seed : int
        Seed of the camera jitter, the noise and the dropouts (three independent
        streams: the dropped detections do not depend on ``noise_px``).
    image_size : (int, int)
        ``(width, height)`` in pixels (the paper's 640 x 480).
    fps, duration : float, optional
        Sampling rate in Hz and length in seconds; default from :data:`MOTIONS`.
    height : float
        The subject's stature in metres.

    Returns
    -------
    Simulation
        The tracks (n_views, n_frames, 15, 2), the 3-D truth (n_frames, 15, 3) and
        the cameras.

    Raises
    ------
    InputError
        For a bad argument.

    """
    n_frames, fps = _frame_count(motion, fps, duration)
    n_views = check_count(n_views, "n_views", 2, MAX_VIEWS)
    check_choice(camera, "camera", CAMERA_MODELS)
    noise_px = check_finite(noise_px, "noise_px")
    if noise_px < 0:
        raise InputError(f"Expected `noise_px` to be non-negative, got {noise_px}.")
    dropout = check_finite(dropout, "dropout")
    if not 0.0 <= dropout < 1.0:
        raise InputError(f"Expected `dropout` to lie in [0, 1), got {dropout}.")
    seed = check_seed(seed)

    points3d = human_motion(motion, fps=fps, duration=duration, height=height)
    cameras = place_cameras(
        n_views,
        camera,
        points=points3d,
        image_size=image_size,
        seed=seed,
        center_azimuth=90.0 if motion == "walk" else 0.0,
    )
    xy = np.stack([c.project(points3d) for c in cameras])
    noise_rng, dropout_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
    )
    noise = noise_rng.standard_normal(xy.shape)
    if noise_px > 0:
        xy = xy + noise_px * noise
    dropped = dropout_rng.random(xy.shape[:3]) < dropout
    xy[dropped] = np.nan
    confidence = np.where(dropped, np.nan, 1.0)
    tracks = Tracks(
        xy=xy,
        confidence=confidence,
        views=tuple(c.name for c in cameras),
        points=POINT_NAMES,
        frames=np.arange(n_frames, dtype=np.int64),
        fps=fps,
    )
    return Simulation(tracks=tracks, points3d=points3d, cameras=cameras, motion=motion)


def _frame_count(motion: str, fps: float | None, duration: float | None) -> tuple[int, float]:
    """Validate the motion and timing; return (n_frames, fps)."""
    check_choice(motion, "motion", tuple(MOTIONS))
    default_duration, default_fps = MOTIONS[motion]
    fps = default_fps if fps is None else check_positive(fps, "fps")
    duration = default_duration if duration is None else check_positive(duration, "duration")
    n_frames = round(duration * fps)
    if n_frames < 1:
        raise InputError(
            f"Expected `duration` * `fps` to give at least one frame, got {duration} s "
            f"at {fps} Hz."
        )
    return int(n_frames), fps
