"""A seeded simulator of the paper's experiment: a moving human seen by fixed cameras.

Tan, Kawabata & Ishikawa film a subject carrying 15 feature points with three
fixed, uncalibrated video cameras (640 x 480 pixels, 10 samples per second):
standing up from a chair and sitting down again (6.5 s, T = 65) and walking
(4.0 s, T = 40). This module builds that experiment procedurally, with known
ground truth, so that the factorization can be checked against it:

- :func:`human_motion` moves a stick-figure skeleton with constant bone lengths
  (anthropometric proportions scaled to the subject's height) by forward
  kinematics of smooth joint-angle curves;
- :func:`place_cameras` sets up cameras around the subject as in a lab;
- :func:`simulate` projects the motion into the cameras, adds pixel noise and
  drops detections, and returns :class:`~mvfactor.tracks.Tracks` with the truth.

Same arguments, same output, bit for bit: all randomness comes from
``np.random.default_rng`` seeded by ``seed``.

Conventions
-----------
World frame (metres): Z up, X the subject's forward direction at the start, Y to
the subject's left (right-handed); the origin is on the floor below the pelvis at
the first frame.

Cameras: ``X_c = R (X - position)`` are camera coordinates; the rows of ``R`` are
the camera axes i (image x, to the right), j (image y, down) and k (the viewing
direction), ``k = i x j``, as in OpenCV and :mod:`mvfactor.cameras`. Images have
their origin at the top-left corner, x to the right and y down, in pixels.
Projection models, with ``X0`` the camera's ``reference_point``:

- ``"perspective"``: ``u = focal * X_c[:2] / X_c[2] + principal_point``;
- ``"weak-perspective"``: ``u = scale * R[:2] (X - X0) + p(X0)``, with
  ``scale = focal / depth(X0)`` and ``p`` the perspective projection. Every
  camera looks at ``X0``, so this is the first-order (Taylor) approximation of
  the perspective camera about ``X0``;
- ``"orthographic"``: the same formula with one ``scale`` shared by all cameras.

The 15 feature points (:data:`POINT_NAMES`) are joint centres, except ``"head"``
(the top of the head, so that its height is the subject's stature when standing
upright), ``"neck"`` (the base of the neck, between the shoulders) and
``"pelvis"`` (the middle of the pelvis, a little above the hip joints).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.tracks import Tracks

__all__ = [
    "CAMERA_MODELS",
    "MOTIONS",
    "POINT_NAMES",
    "SKELETON_EDGES",
    "SimulatedCamera",
    "Simulation",
    "human_motion",
    "place_cameras",
    "simulate",
]

FloatArray = NDArray[np.float64]

#: The 15 feature points, in the order of the point axis of every array here.
POINT_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "pelvis",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
)

_INDEX = {name: index for index, name in enumerate(POINT_NAMES)}

#: The bones, as pairs of indices into :data:`POINT_NAMES` (parent, child): a tree
#: rooted at the pelvis, for drawing stick figures. Every bone is rigid.
SKELETON_EDGES: tuple[tuple[int, int], ...] = tuple(
    (_INDEX[parent], _INDEX[child])
    for parent, child in (
        ("neck", "head"),
        ("neck", "right_shoulder"),
        ("right_shoulder", "right_elbow"),
        ("right_elbow", "right_wrist"),
        ("neck", "left_shoulder"),
        ("left_shoulder", "left_elbow"),
        ("left_elbow", "left_wrist"),
        ("pelvis", "neck"),
        ("pelvis", "right_hip"),
        ("right_hip", "right_knee"),
        ("right_knee", "right_ankle"),
        ("pelvis", "left_hip"),
        ("left_hip", "left_knee"),
        ("left_knee", "left_ankle"),
    )
)

#: The paper's two motions: name -> (duration in seconds, sampling rate in Hz).
MOTIONS: dict[str, tuple[float, float]] = {"sit-stand": (6.5, 10.0), "walk": (4.0, 10.0)}

#: The projection models :class:`SimulatedCamera` knows.
CAMERA_MODELS: tuple[str, ...] = ("orthographic", "weak-perspective", "perspective")

#: The most cameras :func:`place_cameras` spreads around a subject.
MAX_VIEWS = 64

#: Fraction of the half-width and half-height of the image kept free around the
#: projected motion, when the focal length is chosen.
IMAGE_MARGIN = 0.1


# --------------------------------------------------------------------------- body


@dataclass(frozen=True)
class _Body:
    """Segment lengths and offsets in metres (fractions of stature after Winter)."""

    ankle_height: float  # ankle joint above the floor, standing
    shank: float  # knee -> ankle
    thigh: float  # hip -> knee
    hip_half_width: float  # pelvis -> hip joint, sideways
    hip_drop: float  # pelvis -> hip joint, downwards
    trunk: float  # pelvis -> neck
    head: float  # neck -> top of the head
    shoulder_half_width: float  # neck -> shoulder joint, sideways
    shoulder_drop: float  # neck -> shoulder joint, downwards
    upper_arm: float  # shoulder -> elbow
    forearm: float  # elbow -> wrist

    @classmethod
    def of_height(cls, height: float) -> _Body:
        # Heights of the landmarks standing upright, as fractions of stature
        # (Winter, Biomechanics and Motor Control of Human Movement, Fig. 4.1):
        # ankle 0.039, knee 0.285, hip 0.530, shoulder 0.818, top of head 1.0.
        return cls(
            ankle_height=0.039 * height,
            shank=0.246 * height,
            thigh=0.245 * height,
            hip_half_width=0.05 * height,
            hip_drop=0.03 * height,
            trunk=0.27 * height,
            head=0.17 * height,
            shoulder_half_width=0.10 * height,
            shoulder_drop=0.012 * height,
            upper_arm=0.186 * height,
            forearm=0.146 * height,
        )


def _rotation_x(angle: FloatArray) -> FloatArray:
    """(n,) radians -> (n, 3, 3) rotations about X (tilts +Z towards -Y)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1), np.stack([zero, s, c], -1)],
        -2,
    )


def _rotation_y(angle: FloatArray) -> FloatArray:
    """(n,) radians -> (n, 3, 3) rotations about Y (tilts +Z towards +X, forwards)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)],
        -2,
    )


def _rotation_z(angle: FloatArray) -> FloatArray:
    """(n,) radians -> (n, 3, 3) rotations about Z (turns +X towards +Y, to the left)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)],
        -2,
    )


def _apply(rotation: FloatArray, offset: tuple[float, float, float]) -> FloatArray:
    """(n, 3, 3) rotations times one (3,) offset -> (n, 3)."""
    return np.einsum("nij,j->ni", rotation, np.asarray(offset, dtype=np.float64))


@dataclass(frozen=True)
class _Pose:
    """World orientations of the segments, each (n_frames, 3, 3); sides are (right, left)."""

    pelvis: FloatArray
    trunk: FloatArray
    head: FloatArray
    upper_arm: tuple[FloatArray, FloatArray]
    forearm: tuple[FloatArray, FloatArray]
    thigh: tuple[FloatArray, FloatArray]
    shank: tuple[FloatArray, FloatArray]


def _forward_kinematics(body: _Body, pelvis: FloatArray, pose: _Pose) -> FloatArray:
    """Return the (n_frames, 15, 3) joint positions of a pose, from the pelvis outwards.

    Every bone is a fixed vector of the body rotated by a segment orientation, so
    its length never changes.
    """
    points = np.empty((len(pelvis), len(POINT_NAMES), 3))
    points[:, _INDEX["pelvis"]] = pelvis
    neck = pelvis + _apply(pose.trunk, (0.0, 0.0, body.trunk))
    points[:, _INDEX["neck"]] = neck
    points[:, _INDEX["head"]] = neck + _apply(pose.head, (0.0, 0.0, body.head))
    for side, sign in enumerate((-1.0, 1.0)):
        prefix = ("right_", "left_")[side]
        shoulder = neck + _apply(
            pose.trunk, (0.0, sign * body.shoulder_half_width, -body.shoulder_drop)
        )
        elbow = shoulder + _apply(pose.upper_arm[side], (0.0, 0.0, -body.upper_arm))
        wrist = elbow + _apply(pose.forearm[side], (0.0, 0.0, -body.forearm))
        hip = pelvis + _apply(pose.pelvis, (0.0, sign * body.hip_half_width, -body.hip_drop))
        knee = hip + _apply(pose.thigh[side], (0.0, 0.0, -body.thigh))
        ankle = knee + _apply(pose.shank[side], (0.0, 0.0, -body.shank))
        for name, value in (
            ("shoulder", shoulder),
            ("elbow", elbow),
            ("wrist", wrist),
            ("hip", hip),
            ("knee", knee),
            ("ankle", ankle),
        ):
            points[:, _INDEX[prefix + name]] = value
    return points


def _minimum_jerk(s: FloatArray) -> FloatArray:
    """Return the minimum-jerk step 10 s^3 - 15 s^4 + 6 s^5, 0 before s = 0 and 1 after s = 1."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def _bump(phase: FloatArray, centre: float, concentration: float) -> FloatArray:
    """Return a smooth periodic bump (von Mises), 1 at ``centre`` of the unit cycle."""
    return np.exp(concentration * (np.cos(2.0 * np.pi * (phase - centre)) - 1.0))


def _sit_stand(fraction: FloatArray, body: _Body) -> FloatArray:
    """Sit, lean forward, stand up, stay, sit down, over ``fraction`` in [0, 1)."""
    tau = 6.5 * fraction  # the script below is written in seconds of the paper's 6.5 s
    lean = (
        _minimum_jerk((tau - 0.6) / 1.0)
        - _minimum_jerk((tau - 2.0) / 1.0)
        + _minimum_jerk((tau - 3.8) / 0.8)
        - _minimum_jerk((tau - 4.9) / 1.0)
    )
    rise = _minimum_jerk((tau - 1.3) / 1.5) - _minimum_jerk((tau - 4.1) / 1.6)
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
    upper = tuple(_rotation_y(-arm_flexion) @ _rotation_x(sign * abduction) for sign in (-1, 1))
    thigh = _rotation_y(thigh_angle)
    shank = _rotation_y(shank_angle)
    pose = _Pose(
        pelvis=_rotation_z(np.zeros_like(rise)),  # level, facing +X
        trunk=_rotation_y(trunk_angle),
        head=_rotation_y(0.5 * trunk_angle),
        upper_arm=(upper[0], upper[1]),
        forearm=(upper[0] @ _rotation_y(-elbow_flexion), upper[1] @ _rotation_y(-elbow_flexion)),
        thigh=(thigh, thigh),
        shank=(shank, shank),
    )
    return _forward_kinematics(body, pelvis, pose)


def _walk(time: FloatArray, body: _Body, height: float) -> FloatArray:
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
    heading = _rotation_z(pelvis_yaw)
    trunk = (
        _rotation_z(pelvis_yaw - 8.0 * deg * np.cos(turn))  # shoulders counter-rotate
        @ _rotation_y(np.full_like(turn, 4.0 * deg))
        @ _rotation_x(2.0 * deg * stance_right)  # lean over the stance leg
    )
    thighs, shanks, uppers, forearms = [], [], [], []
    for sign, leg_phase in ((-1.0, phase), (1.0, phase + 0.5)):
        hip_flexion = (5.0 + 20.0 * np.cos(2.0 * np.pi * leg_phase)) * deg
        knee_flexion = (
            3.0 + 15.0 * _bump(leg_phase, 0.15, 15.0) + 57.0 * _bump(leg_phase, 0.72, 3.0)
        ) * deg
        hip_abduction = (2.0 + 3.0 * _bump(leg_phase, 0.72, 3.0)) * deg
        thigh = heading @ _rotation_y(-hip_flexion) @ _rotation_x(sign * hip_abduction)
        thighs.append(thigh)
        shanks.append(thigh @ _rotation_y(knee_flexion))
        # The arm swings opposite to the leg of its own side.
        arm_flexion = (5.0 - 15.0 * np.cos(2.0 * np.pi * leg_phase)) * deg
        elbow_flexion = 15.0 * deg + 0.5 * (arm_flexion + 10.0 * deg)
        upper = (
            trunk @ _rotation_y(-arm_flexion) @ _rotation_x(np.full_like(turn, sign * 8.0 * deg))
        )
        uppers.append(upper)
        forearms.append(upper @ _rotation_y(-elbow_flexion))
    pose = _Pose(
        pelvis=heading @ _rotation_x(pelvis_roll),
        trunk=trunk,
        head=trunk @ _rotation_y(np.full_like(turn, -4.0 * deg)),
        upper_arm=(uppers[0], uppers[1]),
        forearm=(forearms[0], forearms[1]),
        thigh=(thighs[0], thighs[1]),
        shank=(shanks[0], shanks[1]),
    )
    sway = -0.02 * (height / 1.7) * stance_right  # the pelvis shifts over the stance foot
    pelvis = np.stack([speed * time, sway, np.zeros_like(time)], -1)
    points = _forward_kinematics(body, pelvis, pose)
    # Lift the body so that the lower ankle is at its standing height: a smooth
    # minimum (within 4 mm) of the two ankles gives the vertical bob of the pelvis.
    ankles = points[:, [_INDEX["right_ankle"], _INDEX["left_ankle"]], 2]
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
    height = _positive(height, "height")
    body = _Body.of_height(height)
    time = np.arange(n_frames, dtype=np.float64) / fps
    if motion == "sit-stand":
        return _sit_stand(time / (n_frames / fps), body)
    return _walk(time, body, height)


# ------------------------------------------------------------------------ cameras


@dataclass(frozen=True, eq=False)
class SimulatedCamera:
    """A virtual camera with known parameters (see the module docstring for conventions).

    Attributes
    ----------
    name : str
        The view label, ``"cam1"``, ``"cam2"``, ...
    model : str
        One of :data:`CAMERA_MODELS`: how :meth:`project` maps points to pixels.
    rotation : (3, 3) array
        World-to-camera rotation; its rows are the camera axes i (image x, to the
        right), j (image y, down) and k (viewing direction), det +1.
    position : (3,) array
        Camera centre in world metres.
    focal : float
        Focal length in pixels of the perspective model.
    principal_point : (2,) array
        Image of the optical axis in pixels: the image centre, ``((w - 1) / 2, (h - 1) / 2)``
        in OpenCV's convention (pixel centres at integer coordinates).
    image_size : (int, int)
        ``(width, height)`` in pixels.
    reference_point : (3,) array
        The world point (metres) the affine models are linearised about; every
        camera of :func:`place_cameras` looks at it.
    scale : float
        Pixels per metre of the affine models: ``focal / depth(reference_point)``
        for weak perspective (and, for information, perspective); one value common
        to all cameras for orthographic.

    """

    name: str
    model: str
    rotation: FloatArray
    position: FloatArray
    focal: float
    principal_point: FloatArray
    image_size: tuple[int, int]
    reference_point: FloatArray
    scale: float

    def __post_init__(self) -> None:
        if self.model not in CAMERA_MODELS:
            raise InputError(
                f"Expected `model` to be one of {_quoted(CAMERA_MODELS)}, got {self.model!r}."
            )
        for name, shape in (
            ("rotation", (3, 3)),
            ("position", (3,)),
            ("principal_point", (2,)),
            ("reference_point", (3,)),
        ):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != shape or not np.isfinite(value).all():
                raise InputError(
                    f"Expected `{name}` to be finite with shape {shape}, got shape {value.shape}."
                )
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "focal", _positive(self.focal, "focal"))
        object.__setattr__(self, "scale", _positive(self.scale, "scale"))
        width, height = self.image_size
        object.__setattr__(self, "image_size", (int(width), int(height)))

    @property
    def depth(self) -> float:
        """Depth of ``reference_point`` along the viewing direction k, metres."""
        return float(self.rotation[2] @ (self.reference_point - self.position))

    @property
    def affine_matrix(self) -> FloatArray:
        """(2, 4) array ``[A | b]`` of the affine models: ``u = A X + b``, X in metres.

        ``A = scale * R[:2]``; for a perspective camera this is the weak-perspective
        approximation about ``reference_point``.
        """
        a = self.scale * self.rotation[:2]
        b = _perspective(self, self.reference_point) - a @ self.reference_point
        return np.hstack([a, b[:, None]])

    def project(self, points: ArrayLike) -> FloatArray:
        """Project world points into the image with the camera's model.

        Parameters
        ----------
        points : (..., 3) array_like
            World coordinates in metres.

        Returns
        -------
        (..., 2) array
            Image coordinates in pixels (x right, y down, origin top-left). For the
            perspective model, points at or behind the camera centre give NaN.

        """
        points = np.asarray(points, dtype=np.float64)
        if points.shape[-1:] != (3,):
            raise InputError(f"Expected `points` to have shape (..., 3), got {points.shape}.")
        if self.model == "perspective":
            return _perspective(self, points)
        return points @ self.affine_matrix[:, :3].T + self.affine_matrix[:, 3]


def _perspective(camera: SimulatedCamera, points: FloatArray) -> FloatArray:
    """Pinhole projection (..., 3) metres -> (..., 2) pixels; NaN at or behind the centre."""
    local = (points - camera.position) @ camera.rotation.T
    depth = local[..., 2:]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = camera.focal * local[..., :2] / np.where(depth > 0, depth, np.nan)
    return uv + camera.principal_point


def _fit(half: FloatArray, extent: FloatArray) -> float:
    """Return the largest magnification that keeps ``extent`` inside the image's margin."""
    return float((1.0 - IMAGE_MARGIN) * np.min(half / np.maximum(extent, 1e-12)))


def _look_at(position: FloatArray, target: FloatArray) -> FloatArray:
    """Return the level (no roll) rotation whose k axis points from ``position`` to ``target``."""
    k = target - position
    k /= np.linalg.norm(k)
    i = np.cross(k, [0.0, 0.0, 1.0])
    i /= np.linalg.norm(i)
    j = np.cross(k, i)
    return np.stack([i, j, k])


def place_cameras(
    n_views: int = 3,
    model: str = "weak-perspective",
    *,
    points: ArrayLike,
    image_size: tuple[int, int] = (640, 480),
    seed: int = 0,
    center_azimuth: float = 0.0,
) -> tuple[SimulatedCamera, ...]:
    """Place cameras around a subject as in a motion lab, each seeing all of ``points``.

    The rule, before a small seeded jitter (azimuth by up to a fifth of the
    spacing and at most 5 deg, height by 0.1 m, distance by 3 %):

    - every camera looks at the centroid ``c`` of ``points``, level (image x
      horizontal, no roll);
    - azimuths (seen from above, counter-clockwise from +X, about ``c``) are
      evenly spread over ``center_azimuth +- h`` with ``h = 45 + 15 (n_views - 2)``
      deg, at most 135 deg: +-45 for two views, -60 / 0 / +60 for three (the
      paper's left, centre and right views, from the subject's right to its
      left), the front and both sides for eight or more;
    - heights of 1.0 to 2.5 m above the floor and distances to ``c`` from ``d``
      to ``2 d``, ``d = max(3 m, 3 r)`` with ``r`` the largest distance of a point
      from ``c``, follow two interleaved low-discrepancy sequences, so that
      neighbouring cameras differ in height and distance (for the paper's motions:
      3-6 m for sitting and standing, about 8-17 m for walking);
    - all cameras have the same focal length (identical cameras, as in the
      paper): the largest at which the perspective and the weak-perspective images
      of ``points`` in every camera keep a margin of :data:`IMAGE_MARGIN` of the
      half-width and half-height of the image. The nearest cameras therefore fill
      their images and the weak-perspective scales ``focal / distance`` differ by
      up to a factor of two. The orthographic ``scale``, common to all cameras, is
      the largest with the same margin in every camera.

    The geometry and focal lengths do not depend on ``model``: changing the model
    only changes how the same cameras project.

    Parameters
    ----------
    n_views : int
        Number of cameras, 2 to 64.
    model : {"orthographic", "weak-perspective", "perspective"}
        The projection model of every camera.
    points : (..., 3) array_like
        World points in metres that every camera must see, e.g. the
        ``(n_frames, n_points, 3)`` output of :func:`human_motion`.
    image_size : (int, int)
        ``(width, height)`` of the images in pixels.
    seed : int
        Seed of the jitter.
    center_azimuth : float
        Azimuth in degrees of the middle of the fan of cameras: 0 in front of a
        subject facing +X, 90 on its left side.

    Returns
    -------
    tuple of SimulatedCamera, length n_views
        Named ``"cam1"``, ``"cam2"``, ... in order of increasing azimuth.

    Raises
    ------
    InputError
        For a bad argument.

    """
    n_views = _count(n_views, "n_views", 2, MAX_VIEWS)
    _model(model)
    width, height = _image_size(image_size)
    rng = np.random.default_rng(_seed(seed))
    center_azimuth = _finite(center_azimuth, "center_azimuth")
    world = np.asarray(points, dtype=np.float64)
    if world.ndim < 1 or world.shape[-1] != 3 or world.size == 0:
        raise InputError(f"Expected `points` to have shape (..., 3), got {world.shape}.")
    world = world.reshape(-1, 3)
    if not np.isfinite(world).all():
        raise InputError("Expected `points` to be finite.")
    target = world.mean(axis=0)
    radius = float(np.linalg.norm(world - target, axis=1).max())
    if radius == 0.0:
        raise InputError("Expected `points` to be spread out, got all points at one place.")

    index = np.arange(n_views)
    half_span = min(45.0 + 15.0 * (n_views - 2), 135.0)
    spacing = 2.0 * half_span / (n_views - 1)
    jitter = rng.uniform(-1.0, 1.0, size=(n_views, 3))
    azimuth = np.radians(
        center_azimuth - half_span + spacing * index + min(5.0, 0.2 * spacing) * jitter[:, 0]
    )
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    heights = np.clip(1.0 + 1.5 * ((0.5 + golden * index) % 1.0) + 0.1 * jitter[:, 1], 1.0, 2.5)
    nearest = max(3.0, 3.0 * radius)
    distance = nearest * (1.0 + (0.2 + (math.sqrt(2.0) - 1.0) * index) % 1.0)
    distance *= 1.0 + 0.03 * jitter[:, 2]
    rise = np.clip(heights - target[2], -0.7 * distance, 0.7 * distance)
    across = np.sqrt(distance**2 - rise**2)
    positions = target + np.stack(
        [across * np.cos(azimuth), across * np.sin(azimuth), rise], axis=-1
    )

    return _aimed_cameras(model, positions, distance, target, world, (width, height))


def _aimed_cameras(
    model: str,
    positions: FloatArray,
    distances: FloatArray,
    target: FloatArray,
    world: FloatArray,
    image_size: tuple[int, int],
) -> tuple[SimulatedCamera, ...]:
    """Identical level cameras at ``positions`` looking at ``target``, all seeing ``world``.

    ``positions`` (n, 3) metres, ``distances`` (n,) their distances to ``target`` (the
    depths of the affine models' reference point), ``world`` (m, 3) the points every image
    must hold. The common focal length and the orthographic scale are the largest that
    keep :data:`IMAGE_MARGIN` free (see :func:`place_cameras`).
    """
    width, height = image_size
    half = np.array([width, height], dtype=np.float64) / 2.0
    rotations = [_look_at(position, target) for position in positions]
    focal = common_scale = math.inf
    for rotation, position, depth in zip(rotations, positions, distances, strict=True):
        local = (world - position) @ rotation.T
        pinhole = local[:, :2] / local[:, 2:]  # perspective image at unit focal length
        flat = (world - target) @ rotation[:2].T  # orthographic image at unit scale
        extent = np.abs(np.vstack([pinhole, flat / depth])).max(axis=0)
        focal = min(focal, _fit(half, extent))
        common_scale = min(common_scale, _fit(half, np.abs(flat).max(axis=0)))
    return tuple(
        SimulatedCamera(
            name=f"cam{number}",
            model=model,
            rotation=rotation,
            position=position,
            focal=focal,
            principal_point=half - 0.5,  # OpenCV's centre: pixel centres at integers
            image_size=(width, height),
            reference_point=target,
            scale=common_scale if model == "orthographic" else focal / float(depth),
        )
        for number, (rotation, position, depth) in enumerate(
            zip(rotations, positions, distances, strict=True), start=1
        )
    )


# --------------------------------------------------------------------- simulation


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
    n_views = _count(n_views, "n_views", 2, MAX_VIEWS)
    _model(camera, "camera")
    noise_px = _finite(noise_px, "noise_px")
    if noise_px < 0:
        raise InputError(f"Expected `noise_px` to be non-negative, got {noise_px}.")
    dropout = _finite(dropout, "dropout")
    if not 0.0 <= dropout < 1.0:
        raise InputError(f"Expected `dropout` to lie in [0, 1), got {dropout}.")
    seed = _seed(seed)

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


# --------------------------------------------------------------------- validation


def _quoted(names: tuple[str, ...] | list[str]) -> str:
    return ", ".join(repr(name) for name in names)


def _model(model: str, name: str = "model") -> None:
    if model not in CAMERA_MODELS:
        raise InputError(
            f"Expected `{name}` to be one of {_quoted(CAMERA_MODELS)}, got {model!r}."
        )


def _finite(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise InputError(f"Expected `{name}` to be a finite number, got {value!r}.")
    return float(value)


def _positive(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not value > 0:
        raise InputError(f"Expected `{name}` to be a positive number, got {value!r}.")
    if not math.isfinite(value):
        raise InputError(f"Expected `{name}` to be finite, got {value!r}.")
    return float(value)


def _count(value: int, name: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise InputError(f"Expected `{name}` to be an integer, got {value!r}.")
    if value < low:
        raise InputError(f"Expected `{name}` to be at least {low}, got {value}.")
    if value > high:
        raise InputError(f"Expected `{name}` to be at most {high}, got {value}.")
    return int(value)


def _seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
        raise InputError(f"Expected `seed` to be a non-negative integer, got {seed!r}.")
    return int(seed)


def _image_size(image_size: tuple[int, int]) -> tuple[int, int]:
    try:
        width, height = image_size
    except (TypeError, ValueError):
        raise InputError(
            f"Expected `image_size` to be (width, height) in pixels, got {image_size!r}."
        ) from None
    for value in (width, height):
        if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
            raise InputError(
                "Expected `image_size` to be two positive integers (width, height), "
                f"got {image_size!r}."
            )
    return int(width), int(height)


def _frame_count(motion: str, fps: float | None, duration: float | None) -> tuple[int, float]:
    """Validate the motion and timing; return (n_frames, fps)."""
    if motion not in MOTIONS:
        raise InputError(
            f"Expected `motion` to be one of {_quoted(list(MOTIONS))}, got {motion!r}."
        )
    default_duration, default_fps = MOTIONS[motion]
    fps = default_fps if fps is None else _positive(fps, "fps")
    duration = default_duration if duration is None else _positive(duration, "duration")
    n_frames = round(duration * fps)
    if n_frames < 1:
        raise InputError(
            f"Expected `duration` * `fps` to give at least one frame, got {duration} s "
            f"at {fps} Hz."
        )
    return int(n_frames), fps
